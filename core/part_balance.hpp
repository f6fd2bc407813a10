#pragma once
// Splits a loop over blocks into one contiguous range per thread, and moves the cuts so that
// the ranges take equal wall time: the work per block varies (contacts that slip cost more) and
// so does the speed of each core on a shared machine, so equal counts do not finish together.
// Used by loops whose result must not depend on where the cuts lie (each range in order).
#include <algorithm>
#include <cmath>
#include <vector>

namespace agglo {

class PartBalance {
 public:
  // Evaluations between two moves of the cuts (the time of one evaluation is noisy).
  static constexpr int kEvery = 8;
  // Imbalance left alone, as a fraction of a part's blocks.
  static constexpr double kSlack = 0.015;

  // Part p of `parts` takes blocks [cuts[p], cuts[p + 1]) of nb; every part gets at least one
  // block while nb >= parts.
  const std::vector<size_t>& cuts(size_t nb, int parts) {
    if (int(split_.size()) != parts + 1) {
      split_.resize(size_t(parts) + 1);
      for (int p = 0; p <= parts; ++p) split_[size_t(p)] = double(p) / parts;
      seconds_.assign(size_t(parts), 0.0);
      evals_ = 0;
    }
    nb_ = nb;
    cut_.resize(size_t(parts) + 1);
    cut_[0] = 0, cut_[size_t(parts)] = nb;
    for (int p = 1; p < parts; ++p) {
      const size_t want = size_t(std::lround(split_[size_t(p)] * double(nb)));
      const size_t lo = std::min(nb, cut_[size_t(p) - 1] + 1), hi = nb > size_t(parts - p) ? nb - size_t(parts - p) : 0;
      cut_[size_t(p)] = std::clamp(want, std::min(lo, hi), std::max(lo, hi));
    }
    return cut_;
  }

  // Part p's wall time in this evaluation (each part from its own thread).
  void record(int p, double seconds) { seconds_[size_t(p)] += seconds; }

  // After an evaluation: every kEvery of them, each cut moves halfway (but at least one block)
  // toward where the times measured since the last move, spread evenly over each part's
  // blocks, would be equal; unless that point lies less than 0.6 of a block away, or less than
  // kSlack of the part's blocks. Closer to half a block a one-block move trades one imbalance
  // for its mirror image; and with many blocks the times of a shared machine scatter by a
  // percent or so. Moves that follow the timing noise each cost the caller a recomputation of
  // what depends on the cuts. Beyond 0.6 the move shortens the longer part by a fifth of a
  // block or more, which matters when blocks are few.
  void rebalance() {
    if (++evals_ < kEvery) return;
    evals_ = 0;
    const size_t parts = seconds_.size();
    double total = 0;
    for (double s : seconds_) total += s;
    if (total > 0 && cut_.size() == parts + 1) {
      size_t p = 0;
      double before = 0;  // time of the parts left of p
      for (size_t q = 1; q < parts; ++q) {
        const double want = total * double(q) / double(parts);
        while (p + 1 < parts && before + seconds_[p] < want) before += seconds_[p++];
        const double frac = seconds_[p] > 0 ? std::clamp((want - before) / seconds_[p], 0.0, 1.0) : 0.5;
        const double now = double(cut_[q]);
        const double target = double(cut_[p]) + frac * double(cut_[p + 1] - cut_[p]);  // in blocks
        if (std::fabs(target - now) < std::max(0.6, kSlack * double(cut_[p + 1] - cut_[p]))) continue;
        const double step = 0.5 * (target - now);
        split_[q] = (now + (std::fabs(step) < 1 ? std::copysign(1.0, step) : step)) / double(nb_);
      }
    }
    std::fill(seconds_.begin(), seconds_.end(), 0.0);
  }

 private:
  std::vector<double> split_;    // the cuts as fractions of the blocks (parts + 1 of them)
  std::vector<double> seconds_;  // each part's time since the last move
  std::vector<size_t> cut_;      // the cuts of the last cuts() (what the times were measured on)
  size_t nb_ = 0;                // and its blocks
  int evals_ = 0;
};

}  // namespace agglo
