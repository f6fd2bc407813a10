// A non-adhesive, frictionless linear spring-dashpot: F = k δ + c dδ/dt along the normal while
// the spheres overlap (δ > 0). The force is not clamped, so with damping it can pull briefly
// while the spheres separate. Exists to show that laws are swappable and as an exactly
// elastic reference (c = 0) for integrator tests.
#include <cmath>
#include <limits>

#include "core/registry.hpp"
#include "core/simulation.hpp"

namespace agglo {
namespace {

struct SpringState {
  double damping_force = 0;  // at the previous evaluation, for the trapezoidal work
  double delta = 0;          // overlap at the previous evaluation
};

class LinearSpring final : public Engine {
 public:
  explicit LinearSpring(const Params& p) : k_(p.real("stiffness")), c_(p.real("damping")) {}
  EngineKind kind() const override { return EngineKind::Law; }

  void setup(Simulation& sim) override {
    auto& e = sim.scene.energy;
    stored_ = e.channel("stored.normal", EnergyKind::Stored);
    if (c_ > 0) dissipated_ = e.channel("dissipated.viscous", EnergyKind::Dissipated);
  }

  void step(Simulation& sim) override {
    auto& p = sim.scene.particles;
    auto& pairs = sim.scene.pairs;
    auto& state = pairs.state<SpringState>("law.linear_spring");
    double dissipated = 0;
    for (size_t k = 0; k < pairs.size(); ++k) {
      const uint32_t i = pairs.first[k], j = pairs.second[k];
      const Vec3 d = p.pos[i] - p.pos[j];
      const double dist = d.norm(), delta = p.radius[i] + p.radius[j] - dist;
      SpringState& s = state[k];
      if (delta <= 0) {
        if (pairs.bonded[k]) dissipated += 0.5 * s.damping_force * (0 - s.delta);
        pairs.bonded[k] = 0;
        s = SpringState{};
        continue;
      }
      const Vec3 n = d / dist;
      const double rate = -(p.vel[i] - p.vel[j]).dot(n);
      const double fd = c_ * rate;
      // Work of the dashpot over the step, trapezoidal in the force; a pair entering contact
      // starts from zero overlap.
      const double delta_prev = pairs.bonded[k] ? s.delta : 0.0;
      dissipated += 0.5 * ((pairs.bonded[k] ? s.damping_force : 0.0) + fd) * (delta - delta_prev);
      const Vec3 f = (k_ * delta + fd) * n;
      p.force[i] += f;
      p.force[j] -= f;
      pairs.bonded[k] = 1;
      s = {fd, delta};
    }
    if (c_ > 0) sim.scene.energy.book(dissipated_, dissipated);
  }

  void measure_energy(const Simulation& sim, EnergyLedger& e) const override {
    const auto& pairs = sim.scene.pairs;
    const auto& p = sim.scene.particles;
    double u = 0;
    for (size_t k = 0; k < pairs.size(); ++k) {
      if (!pairs.bonded[k]) continue;
      const double delta = p.radius[pairs.first[k]] + p.radius[pairs.second[k]] -
                           (p.pos[pairs.first[k]] - p.pos[pairs.second[k]]).norm();
      if (delta > 0) u += 0.5 * k_ * delta * delta;
    }
    e.book(stored_, u);
  }

  // Velocity Verlet is stable for ω dt < 2 with ω² = k/μ; μ is at least half the lightest mass.
  double max_stable_dt(const Simulation& sim) const override {
    double m = std::numeric_limits<double>::infinity();
    for (double x : sim.scene.particles.mass) m = std::min(m, x);
    return std::isfinite(m) ? 2 * std::sqrt(0.5 * m / k_) : 0;
  }

 private:
  double k_, c_;
  size_t stored_ = 0, dissipated_ = 0;
};

const Registrar reg{EnginePlugin{
    "law.linear_spring", EngineKind::Law,
    "Linear spring-dashpot along the normal, F = k δ + c dδ/dt for overlap δ > 0 (not clamped: "
    "with damping it can pull while the spheres separate); frictionless and non-adhesive. "
    "Books stored.normal and dissipated.viscous.",
    {real("stiffness", "N/m", 50, 1e-12, 1e12, "normal spring constant k"),
     real("damping", "N s/m", 0, 0, 1e6, "normal dashpot coefficient c (0: perfectly elastic)")},
    [](const Params& p) { return std::make_unique<LinearSpring>(p); }}};

}  // namespace
}  // namespace agglo
