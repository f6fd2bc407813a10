// The particle pass (Engine::move_piece, observe_piece): every particle once per step, in one
// piece per thread; within a piece every engine's move before any engine's observation; the
// forces cleared after both; and step() told how many pieces there were.
#include <catch2/catch.hpp>
#include <omp.h>

#include <vector>

#include "core/simulation.hpp"
#include "core/thread_team.hpp"

using namespace agglo;

namespace {

// Records what the pass shows it: the pieces, and for every particle the order of the calls.
class Witness final : public Engine {
 public:
  Witness(std::vector<int>& log, int tag, const double& x_after_moves)
      : log_(log), tag_(tag), x_after_moves_(x_after_moves) {}
  EngineKind kind() const override { return EngineKind::Generic; }
  void move_piece(Simulation& sim, int, long b, long e) override {
    for (long i = b; i < e; ++i) {
      log_[size_t(i)] = log_[size_t(i)] * 10 + tag_;
      sim.scene.particles.pos[size_t(i)].x() += 1;  // visible to every observer of the piece
    }
  }
  void observe_piece(const Simulation& sim, int piece, long b, long e) override {
    for (long i = b; i < e; ++i) {
      log_[size_t(i)] = log_[size_t(i)] * 10 + tag_ + 5;
      not_moved[piece] += sim.scene.particles.pos[size_t(i)].x() != x_after_moves_;
      cleared_early[piece] += sim.scene.particles.force[size_t(i)].x() != 7.0;
    }
    piece_begin[piece] = b, piece_end[piece] = e;
  }
  void step(Simulation& sim) override {
    pieces_seen = sim.pass_pieces();
    // The last engine leaves forces for the next step's observers to find.
    if (tag_ == 2)
      for (auto& f : sim.scene.particles.force) f.x() = 7.0;
  }
  // Per piece (pieces run at once): where it was, and particles seen unmoved or cleared.
  int pieces_seen = -1;
  long piece_begin[ThreadTeam::kMaxThreads] = {}, piece_end[ThreadTeam::kMaxThreads] = {};
  long not_moved[ThreadTeam::kMaxThreads] = {}, cleared_early[ThreadTeam::kMaxThreads] = {};

 private:
  std::vector<int>& log_;
  int tag_;
  const double& x_after_moves_;
};

}  // namespace

TEST_CASE("the particle pass visits every particle once per step, moves before observations",
          "[unit][pass]") {
  const int threads = GENERATE(1, 2, 3);
  const size_t n = GENERATE(size_t(100), size_t(5000));  // serial below 1024 particles
  INFO(threads << " threads, " << n << " particles");
  omp_set_num_threads(threads);
  Simulation sim;
  sim.scene.dt = 1;
  for (size_t i = 0; i < n; ++i) sim.scene.particles.add_sphere(Vec3(0, 0, 0), 1, 1);
  std::vector<int> log(n, 0);
  double x_after_moves = 0;
  auto a = std::make_unique<Witness>(log, 1, x_after_moves);
  auto b = std::make_unique<Witness>(log, 2, x_after_moves);
  Witness &first = *a, &second = *b;
  sim.add(std::move(a));
  sim.add(std::move(b));
  sim.setup();
  for (auto& f : sim.scene.particles.force) f.x() = 7.0;
  CHECK(sim.pass_pieces() == 0);  // setup makes no pass
  for (int s = 0; s < 3; ++s) {
    std::fill(log.begin(), log.end(), 0);
    x_after_moves += 2;  // both engines move every particle by 1
    sim.step();
    // Per particle: move 1, move 2, observe 1, observe 2 (digits 1, 2, 6, 7), once each.
    for (size_t i = 0; i < n; ++i) REQUIRE(log[i] == 1267);
    for (const auto& f : sim.scene.particles.force) REQUIRE(f.x() == 7.0);  // set by step() again
  }
  for (int k = 0; k < ThreadTeam::kMaxThreads; ++k) {
    CHECK(first.not_moved[k] == 0);
    CHECK(first.cleared_early[k] == 0);  // the clearing comes after the observers
  }
  const int pieces = n > 1024 ? threads : 1;
  CHECK(first.pieces_seen == pieces);
  CHECK(second.pieces_seen == pieces);
  CHECK(sim.pass_pieces() == 0);  // a completed step leaves none
  long at = 0;
  for (int k = 0; k < pieces; ++k) {
    CHECK(second.piece_begin[k] == at);
    at = second.piece_end[k];
  }
  CHECK(at == long(n));
  omp_set_num_threads(omp_get_num_procs());
}

TEST_CASE("the particle pass clears forces and torques, keeping the previous forces on request",
          "[unit][pass]") {
  omp_set_num_threads(2);
  Simulation sim;
  sim.scene.dt = 1;
  for (int i = 0; i < 3000; ++i) sim.scene.particles.add_sphere(Vec3(i, 0, 0), 0.1, 1);
  sim.keep_previous_forces();
  sim.setup();
  auto& p = sim.scene.particles;
  for (size_t i = 0; i < p.size(); ++i) p.force[i] = Vec3(double(i), 1, 2), p.torque[i] = Vec3(3, 4, 5);
  sim.begin_step();
  for (size_t i = 0; i < p.size(); ++i) {
    REQUIRE(p.force[i] == Vec3::Zero());
    REQUIRE(p.torque[i] == Vec3::Zero());
    REQUIRE(p.prev_force[i] == Vec3(double(i), 1, 2));
  }
  omp_set_num_threads(omp_get_num_procs());
}
