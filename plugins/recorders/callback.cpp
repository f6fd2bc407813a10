// Calls a user function (Lua, Python, C++) every N steps: custom diagnostics without
// recompiling. The function may read the scene and may call request_stop().
#include "core/registry.hpp"
#include "core/simulation.hpp"

namespace agglo {
namespace {

class CallbackRecorder final : public Engine {
 public:
  explicit CallbackRecorder(const Params& p)
      : every_(uint64_t(p.integer("every"))), fn_(p.callback("fn")), at_start_(p.flag("at_start")) {}
  EngineKind kind() const override { return EngineKind::Recorder; }
  void start(Simulation& sim) override {
    if (at_start_) fn_(sim);
  }
  bool observes(uint64_t step) const override { return step % every_ == 0; }
  void step(Simulation& sim) override {
    if (sim.scene.step % every_ == 0) fn_(sim);
  }

 private:
  uint64_t every_;
  Callback fn_;
  bool at_start_;
};

const Registrar reg{EnginePlugin{
    "recorder.callback", EngineKind::Recorder,
    "Calls a user function with the simulation every N steps (custom diagnostics).",
    {integer("every", 1000, 1, 1e12, "steps between calls"),
     callback("fn", "function(sim) called every N steps"),
     flag("at_start", false, "also call it once before the first step")},
    [](const Params& p) { return std::make_unique<CallbackRecorder>(p); }}};

}  // namespace
}  // namespace agglo
