#pragma once
// A simulation is a Scene (the data) plus an ordered list of engines (the behaviour).
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/energy.hpp"
#include "core/engine.hpp"
#include "core/pairs.hpp"
#include "core/particles.hpp"

namespace agglo {

struct Scene {
  Particles particles;
  PairList pairs;
  EnergyLedger energy;
  double time = 0, dt = 0;
  uint64_t step = 0;
  // Where the loops over particles cut [0, n) between threads (parallel_pieces' `cuts`). The
  // engine with the step's largest share of work per particle (a contact law, whose cuts
  // follow the threads' measured times) sets them, so that every particle loop gives a thread
  // the particles whose cache lines that thread last wrote. Empty or stale: equal pieces.
  std::vector<long> particle_cuts;
  std::mt19937_64 rng{0};  // for engines that need randomness; part of the checkpoint
};

struct RunOptions {
  uint64_t steps = 0;  // run this many steps (0: not a criterion)
  double time = 0;     // or until scene.time reaches this duration from the start (0: not used)
  std::function<bool(Simulation&)> until;  // or until this returns true (checked every step)
  bool progress = false;                   // progress bar on stderr
  // Called once the run has stopped and settled, before the engines finish: a caller whose
  // runs a signal stops takes its checkpoint here, so that the recorders' state in it is that
  // of the last step and not of their final flush (a resumed run then writes the same files).
  std::function<void(Simulation&)> before_finish;
};

class Simulation {
 public:
  Scene scene;

  void add(std::unique_ptr<Engine> e);
  const std::vector<std::unique_ptr<Engine>>& engines() const { return engines_; }
  // The first engine of that name (registry name, e.g. "law.adhesive_friction"), or null.
  Engine* find(const std::string& name) const;

  // Largest reach() of the laws: how far beyond touching contacts may persist.
  double reach() const;
  // Smallest stable step any engine demands (infinity if none has an opinion).
  double stable_dt_limit() const;
  // Refuse dt above the stability limit unless the user insists.
  bool allow_unstable_dt = false;
  // Engines that need the forces of the previous evaluation (Particles::prev_force) say so in
  // their setup(); a step then swaps the force arrays instead of only zeroing them.
  void keep_previous_forces() { keep_prev_force_ = true; }

  // Wall time spent in each engine (begin_step + step) and in the particle pass (every
  // engine's move_piece and observe_piece, and the clearing of the forces), summed over the
  // steps made while `timing` was on (two clock reads per engine and step).
  bool timing = false;
  struct EngineTime {
    std::string name;
    double seconds;
  };
  std::vector<EngineTime> timings() const;

  // Runs one step of every engine: begin_step() (every engine's begin_step, then the particle
  // pass), then every engine's step(). Calls setup() first if not done yet.
  void step();
  // The first phase of a step: every engine's begin_step, then the particle pass (see
  // Engine::move_piece). Public for tests that call the engines' step() themselves.
  void begin_step();
  // The number of pieces of the particle pass made since the last completed step() (0: none,
  // as in setup()'s initial evaluation).
  int pass_pieces() const { return pass_pieces_; }
  // Runs until one of the criteria in `o` is met; returns the number of steps made.
  uint64_t run(const RunOptions& o);
  // Stops a running run() after the current step (e.g. from a callback or a signal handler).
  void request_stop() { stop_requested_ = true; }
  // True during a step of run() that another step follows and that no engine observes (see
  // Engine::observes): an integrator may leave the end of its update pending.
  bool step_unobserved() const { return step_unobserved_; }

  // The run in progress, or the last one (for checkpoints): whether it is still running, the
  // step it started at, and the absolute step at which it ends (0: by `until` or stop only).
  struct RunProgress {
    bool active = false;
    uint64_t start_step = 0, end_step = 0;
  };
  const RunProgress& current_run() const { return run_; }
  // Free-form text recorded in checkpoints (the Lua layer puts the scene script, its
  // overrides and the point in the script there, so that `agglo resume` can re-run it).
  std::map<std::string, std::string> info;

  // Recomputes the kinetic and stored channels of the ledger from every engine.
  void measure_energy();
  // Runs setup() on every engine once, then evaluates the initial forces (colliders and
  // laws run their step() once at the initial time). Idempotent.
  void setup();

 private:
  void check_dt();
  void particle_pass();
  bool observed(uint64_t step) const;
  void settle();
  std::vector<std::unique_ptr<Engine>> engines_;
  std::vector<double> engine_seconds_;  // per engine, then one entry for the particle pass
  bool set_up_ = false;
  double checked_dt_ = 0;  // the dt last checked against the stability limit
  RunProgress run_;
  volatile bool stop_requested_ = false;
  bool step_unobserved_ = false;
  bool keep_prev_force_ = false;
  int pass_pieces_ = 0;
};

}  // namespace agglo
