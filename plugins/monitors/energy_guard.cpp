// Stops a run whose energy ledger no longer closes: an unstable time step makes the energy
// explode long before any number overflows. Every N steps, kinetic + stored + dissipated is
// compared with its value at the start; a drift beyond `tolerance` times the initial energy
// scale (the larger of the kinetic and the magnitude of the stored energy) is an error that
// names the step and the fastest particle. A healthy run closes to ~1e-3 (docs/accuracy.md).
#include <cmath>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "core/simulation.hpp"

namespace agglo {
namespace {

class EnergyGuard final : public Engine {
 public:
  explicit EnergyGuard(const Params& p)
      : every_(uint64_t(p.integer("every"))), tolerance_(p.real("tolerance")) {}
  EngineKind kind() const override { return EngineKind::Generic; }

  void start(Simulation& sim) override {
    sim.measure_energy();
    const auto& e = sim.scene.energy;
    initial_ = e.total();
    scale_ = std::max(e.total(EnergyKind::Kinetic), std::fabs(e.total(EnergyKind::Stored)));
  }

  bool observes(uint64_t step) const override { return step % every_ == 0; }
  void step(Simulation& sim) override {
    if (sim.scene.step % every_ != 0 || !(scale_ > 0)) return;
    sim.measure_energy();
    const double drift = sim.scene.energy.total() - initial_;
    if (std::fabs(drift) <= tolerance_ * scale_) return;
    const auto& p = sim.scene.particles;
    size_t fastest = 0;
    for (size_t i = 1; i < p.size(); ++i)
      if (p.vel[i].squaredNorm() > p.vel[fastest].squaredNorm()) fastest = i;
    throw Error("energy ledger drifted by " + format_number(drift / scale_) +
                    " of the initial energy scale at step " + std::to_string(sim.scene.step) +
                    " (t = " + format_number(sim.scene.time) + " s); fastest: particle " +
                    std::to_string(fastest) + " at " + format_number(p.vel[fastest].norm()) +
                    " m/s",
                "monitor.energy_guard",
                "the energy is exploding: is dt above the stability limit (sim:stable_dt())?");
  }

  std::string save_state() const override {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g %.17g", initial_, scale_);
    return buf;
  }
  void load_state(const std::string& bytes) override {
    if (!bytes.empty()) std::sscanf(bytes.c_str(), "%lf %lf", &initial_, &scale_);
  }

 private:
  uint64_t every_;
  double tolerance_, initial_ = 0, scale_ = 0;
};

const Registrar reg{EnginePlugin{
    "monitor.energy_guard", EngineKind::Generic,
    "Stops the run when kinetic + stored + dissipated energy drifts from its initial value by "
    "more than `tolerance` times the initial energy scale (max of kinetic and |stored|), naming "
    "the step and the fastest particle: catches an exploding energy while it is still finite.",
    {integer("every", 1000, 1, 1e12, "steps between checks (each costs one energy measurement)"),
     real("tolerance", "1", 0.1, 1e-9, 1e6, "largest allowed drift, relative to the initial energy scale")},
    [](const Params& p) { return std::make_unique<EnergyGuard>(p); }}};

}  // namespace
}  // namespace agglo
