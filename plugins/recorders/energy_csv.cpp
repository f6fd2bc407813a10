// Writes the energy ledger over time as CSV: step, time, every channel, the total and its
// drift from the first row. Rows are kept in memory and the file is rewritten atomically
// every `flush_every` rows and at the end of each run, so it is never truncated.
#include <cstdio>
#include <sstream>

#include "core/atomic_file.hpp"
#include "core/registry.hpp"
#include "core/simulation.hpp"

namespace agglo {
namespace {

class EnergyCsv final : public Engine {
 public:
  explicit EnergyCsv(const Params& p)
      : every_(uint64_t(p.integer("every"))), flush_every_(uint64_t(p.integer("flush_every"))),
        file_(p.text("file")) {}
  EngineKind kind() const override { return EngineKind::Recorder; }

  void start(Simulation& sim) override { record(sim); }
  bool observes(uint64_t step) const override { return step % every_ == 0; }
  void step(Simulation& sim) override {
    if (sim.scene.step % every_ == 0) record(sim);
  }
  void finish(Simulation& sim) override {
    if (rows_.empty() || last_step_ != sim.scene.step) record(sim);
    write();
  }

  // The rows so far, so that a resumed run continues the same file.
  std::string save_state() const override {
    std::ostringstream o;
    o.precision(17);
    o << initial_ << '\n' << last_step_ << '\n' << names_.size() << '\n';
    for (const auto& n : names_) o << n << '\n';
    for (const auto& r : rows_) o << r << '\n';
    return o.str();
  }
  void load_state(const std::string& bytes) override {
    if (bytes.empty()) return;
    std::istringstream in(bytes);
    size_t n_names = 0;
    in >> initial_ >> last_step_ >> n_names;
    in.ignore();
    names_.assign(n_names, "");
    for (auto& n : names_) std::getline(in, n);
    rows_.clear();
    for (std::string r; std::getline(in, r);) rows_.push_back(r);
  }

 private:
  void record(Simulation& sim) {
    sim.measure_energy();
    const auto& ch = sim.scene.energy.channels();
    if (names_.empty() || names_.size() != ch.size()) {
      names_.clear();
      for (const auto& c : ch) names_.push_back(c.name);
    }
    const double total = sim.scene.energy.total();
    if (rows_.empty()) initial_ = total;
    std::ostringstream row;
    row.precision(12);
    row << sim.scene.step << ',' << sim.scene.time;
    for (const auto& c : ch) row << ',' << c.value;
    row << ',' << total << ',' << total - initial_;
    rows_.push_back(row.str());
    last_step_ = sim.scene.step;
    if (rows_.size() % flush_every_ == 0) write();
  }

  void write() const {
    AtomicFile f(file_);
    auto& o = f.stream();
    o << "step,time";
    for (const auto& n : names_) o << ',' << n;
    o << ",total,drift\n";
    for (const auto& r : rows_) o << r << '\n';
    f.commit();
  }

  uint64_t every_, flush_every_;
  std::string file_;
  std::vector<std::string> names_, rows_;
  double initial_ = 0;
  uint64_t last_step_ = 0;
};

const Registrar reg{EnginePlugin{
    "recorder.energy_csv", EngineKind::Recorder,
    "Energy ledger to CSV every N steps: step, time [s], each channel [J], total [J] and drift "
    "(total minus its first value) [J]. Written atomically.",
    {integer("every", 1000, 1, 1e12, "steps between rows"),
     integer("flush_every", 100, 1, 1e12, "rows between rewrites of the file"),
     text("file", "energy.csv", "output file")},
    [](const Params& p) { return std::make_unique<EnergyCsv>(p); }}};

}  // namespace
}  // namespace agglo
