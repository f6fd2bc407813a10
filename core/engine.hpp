#pragma once
// An engine is one pluggable step of the loop. Simulation::step() calls, in list order,
// begin_step() on every engine, then makes the particle pass (move_piece and observe_piece of
// every engine, e.g. the integrator's first half kick and drift, then the forces and torques
// cleared), then calls step() on every engine (collider, laws, the integrator's closing kick,
// recorders). Recorders therefore see positions, velocities and forces of one instant
// (a closing kick that no engine observes may wait for the next particle pass: see observes()).
// Colliders and laws also run step() once inside Simulation::setup() to evaluate the initial
// forces, so a law's step() must tolerate being called twice at the same scene time (history
// that integrates over time uses the time elapsed since the law's previous evaluation).
#include <cstdint>
#include <string>

#include "core/params.hpp"

namespace agglo {

class Simulation;
class EnergyLedger;

enum class EngineKind { Collider, Law, Integrator, Recorder, Generic };
const char* to_string(EngineKind k);

class Engine {
 public:
  virtual ~Engine() = default;
  virtual EngineKind kind() const = 0;

  // Once, before the first step of the first run (all engines are in the list by then).
  virtual void setup(Simulation&) {}
  // Once, after setup() and the initial force evaluation: the initial state is complete
  // (recorders take their first record here).
  virtual void start(Simulation&) {}
  virtual void begin_step(Simulation&) {}
  // The particle pass: all the per-particle work of a step's start that needs nothing from
  // other particles, in one pass over each thread's piece of the particles (one hand-out of
  // work to the threads instead of one per loop). Pieces follow scene.particle_cuts; for each
  // piece [begin, end), every engine's move_piece runs in list order, then every engine's
  // observe_piece, then the piece's forces and torques are cleared. Pieces run at once on
  // different threads: a hook touches only the particles [begin, end) and its own slot
  // `piece` (< ThreadTeam::kMaxThreads) of a partial result; step() finds the number of
  // pieces in Simulation::pass_pieces().
  virtual void move_piece(Simulation&, int piece, long begin, long end) {}
  virtual void observe_piece(const Simulation&, int piece, long begin, long end) {}
  virtual void step(Simulation&) = 0;
  // At the end of every run (flush files, print a report).
  virtual void finish(Simulation&) {}

  // Whether step() looks at the scene in the step that brings scene.step to `step`. Between
  // two steps of a run that nothing looks at, an integrator may leave the end of its update
  // for the start of the next step (one pass over the particles instead of two); settle()
  // completes it. Recorders and generic engines look at every step unless they say otherwise.
  virtual bool observes(uint64_t step) const {
    return kind() == EngineKind::Recorder || kind() == EngineKind::Generic;
  }
  // Completes an update left pending, so that the scene is that of one instant again (called
  // at the end of every run, also when it ends by an error).
  virtual void settle(Simulation&) {}

  // Adds this engine's kinetic or stored energy to the ledger's state channels.
  virtual void measure_energy(const Simulation&, EnergyLedger&) const {}
  // Laws: how far beyond touching (surface gap, m) an existing contact may persist, so the
  // collider keeps such pairs in its list.
  virtual double reach() const { return 0; }
  // Integrators and laws: the largest stable time step they allow for this scene (s);
  // 0 means no limit.
  virtual double max_stable_dt(const Simulation&) const { return 0; }

  // Checkpoints: internal state that is neither in the scene nor in the parameters and that
  // changes results (counters, history), as bytes. On restart load_state() is called after
  // setup() and after one evaluation of colliders and laws at the restored instant (which
  // warms caches such as the time of the previous evaluation). Default: no such state.
  virtual std::string save_state() const { return {}; }
  virtual void load_state(const std::string& bytes) {}

  const std::string& name() const { return name_; }
  const Params& params() const { return params_; }
  // Set by the registry when it builds the engine.
  void set_identity(std::string name, Params p) { name_ = std::move(name), params_ = std::move(p); }

 private:
  std::string name_;
  Params params_;
};

}  // namespace agglo
