// recorder.checkpoint: writes a checkpoint of the whole simulation every N steps and/or every
// M minutes of wall time (core/checkpoint.hpp), atomically, so a killed run can continue with
// `agglo resume FILE`. Its file is also where SIGTERM/SIGINT checkpoints go. Put it after the
// integrator (it checks): a checkpoint is the state between two steps.
#include <chrono>

#include "core/checkpoint.hpp"
#include "core/error.hpp"
#include "core/registry.hpp"
#include "core/simulation.hpp"

namespace agglo {
namespace {

class CheckpointRecorder final : public Engine {
 public:
  explicit CheckpointRecorder(const Params& p)
      : every_(uint64_t(p.integer("every"))), seconds_(60 * p.real("minutes")),
        file_(p.text("file")) {}
  EngineKind kind() const override { return EngineKind::Recorder; }

  void setup(Simulation& sim) override {
    bool seen_self = false;
    for (const auto& e : sim.engines()) {
      if (e.get() == this) seen_self = true;
      else if (seen_self && e->kind() != EngineKind::Recorder)
        throw Error(std::string("must come after every collider, law and integrator (") +
                        e->name() + " follows it)",
                    "recorder.checkpoint", "add it after the integrator");
    }
    last_ = std::chrono::steady_clock::now();
  }

  bool observes(uint64_t step) const override { return (every_ && step % every_ == 0) || time_due(); }
  void step(Simulation& sim) override {
    const bool by_steps = every_ && sim.scene.step % every_ == 0;
    // (A time that fell due after observes() was asked waits for the next step, which then
    // is observed: a checkpoint is the state of one instant.)
    const bool by_time = time_due() && !sim.step_unobserved();
    if (!by_steps && !by_time) return;
    checkpoint::save(sim, file_);
    last_ = std::chrono::steady_clock::now();
  }

 private:
  bool time_due() const {
    return seconds_ > 0 &&
           std::chrono::duration<double>(std::chrono::steady_clock::now() - last_).count() >= seconds_;
  }
  uint64_t every_;
  double seconds_;
  std::string file_;
  std::chrono::steady_clock::time_point last_;
};

const Registrar reg{EnginePlugin{
    "recorder.checkpoint", EngineKind::Recorder,
    "Writes a checkpoint of the whole simulation (scene, contacts and their state, engines, "
    "energy ledger, RNG, clock) every N steps and/or every M minutes, atomically; continue "
    "with `agglo resume FILE`. SIGTERM/SIGINT checkpoints go to the same file. Must come "
    "after the integrator.",
    {integer("every", 0, 0, 1e15, "steps between checkpoints (0: not by steps)"),
     real("minutes", "min", 0, 0, 1e9, "wall-clock minutes between checkpoints (0: not by time)"),
     text("file", checkpoint::kDefaultFile, "checkpoint file (overwritten each time)")},
    [](const Params& p) { return std::make_unique<CheckpointRecorder>(p); }}};

}  // namespace
}  // namespace agglo
