// Velocity Verlet for translation and rotation of spheres (isotropic inertia).
// move_piece (the particle pass): half kick with the forces of the previous evaluation, drift,
//             rotate.
// step:       closing half kick with the new forces, advance the clock, check for NaN.
// Within a run, a step that nothing observes leaves its closing kick to the next particle
// pass, which then makes both half kicks in one pass over the particles (the same
// arithmetic, in the same order, so the same bits); settle() makes a pending kick at the end
// of a run.
#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "core/registry.hpp"
#include "core/simulation.hpp"

namespace agglo {
namespace {

// Below this many particles a parallel loop costs more in thread wake-ups than it saves.
constexpr long kParallelMin = 1024;

// Particles [begin, end): half kick (two, the previous step's closing one first, if
// ClosingKick), drift, and the orientation update for turns of less than 0.02 rad (larger ones
// are left unchanged and counted). Raw arrays (Vec3 and Quat are packed doubles; Eigen stores a
// quaternion as x, y, z, w) and restrict so that it vectorises.
template <bool ClosingKick>
long kick_drift_rotate(long begin, long end, double dt, double* __restrict x, double* __restrict v,
                       double* __restrict w, double* __restrict q, const double* __restrict f,
                       const double* __restrict t, const double* __restrict m,
                       const double* __restrict inertia) {
  const double h = 0.5 * dt, hh = h * h;
  long large_turns = 0;
#pragma omp simd reduction(+ : large_turns)
  for (long i = begin; i < end; ++i) {
    const double km = h / m[i], ki = h / inertia[i];
    const long a = 3 * i, b = a + 1, c = a + 2;
    double vx = v[a], vy = v[b], vz = v[c], wx = w[a], wy = w[b], wz = w[c];
    for (int kicks = ClosingKick ? 2 : 1; kicks > 0; --kicks) {
      vx = vx + km * f[a], vy = vy + km * f[b], vz = vz + km * f[c];
      wx = wx + ki * t[a], wy = wy + ki * t[b], wz = wz + ki * t[c];
    }
    v[a] = vx, v[b] = vy, v[c] = vz;
    w[a] = wx, w[b] = wy, w[c] = wz;
    x[a] += dt * vx, x[b] += dt * vy, x[c] += dt * vz;
    // Rotation by |omega| dt about omega: the quaternion (cos a/2, sin(a/2) omega/|omega|).
    // For a/2 < 0.01 (the usual case: |omega| dt ~ 1e-4) by Taylor series in (a/2)^2, exact to
    // round-off, written as sin(a/2)/|omega| = (dt/2) (1 - (a/2)^2/6 ...) so that omega = 0
    // needs no test; a larger turn is left to the caller (the identity here). No square root
    // and no division (the series' coefficients are reciprocals): at 8 lanes they cost more
    // than all the rest of the loop.
    const double h2 = hh * (wx * wx + wy * wy + wz * wz);
    const bool small = h2 < 1e-4;
    large_turns += small ? 0 : 1;
    const double sa = small ? h * (1 - h2 * (1.0 / 6) * (1 - h2 * (1.0 / 20) * (1 - h2 * (1.0 / 42)))) : 0.0;
    const double rw =
        small ? 1 - h2 * 0.5 * (1 - h2 * (1.0 / 12) * (1 - h2 * (1.0 / 30) * (1 - h2 * (1.0 / 56)))) : 1.0;
    const double rx = sa * wx, ry = sa * wy, rz = sa * wz;
    const long k = 4 * i;
    const double ox = q[k], oy = q[k + 1], oz = q[k + 2], ow = q[k + 3];
    // (rw, r) * (ow, o) (Hamilton product), then normalised.
    const double nx = rw * ox + rx * ow + ry * oz - rz * oy;
    const double ny = rw * oy - rx * oz + ry * ow + rz * ox;
    const double nz = rw * oz + rx * oy - ry * ox + rz * ow;
    const double nw = rw * ow - rx * ox - ry * oy - rz * oz;
    // |n|^2 = 1 + e with e of the order of round-off: one Newton step towards 1/|n|,
    // 1 - e/2, is exact to round-off (its error is 3e^2/8), without a square root.
    const double inv = 1.5 - 0.5 * (nx * nx + ny * ny + nz * nz + nw * nw);
    q[k] = nx * inv, q[k + 1] = ny * inv, q[k + 2] = nz * inv, q[k + 3] = nw * inv;
  }
  return large_turns;
}

// Particles [begin, end): half kick.
void kick(long begin, long end, double h, double* __restrict v, double* __restrict w,
          const double* __restrict f, const double* __restrict t, const double* __restrict m,
          const double* __restrict inertia) {
#pragma omp simd
  for (long i = begin; i < end; ++i) {
    const double km = h / m[i], ki = h / inertia[i];
    for (int c = 0; c < 3; ++c) {
      v[3 * i + c] += km * f[3 * i + c];
      w[3 * i + c] += ki * t[3 * i + c];
    }
  }
}

class VelocityVerlet final : public Engine {
 public:
  explicit VelocityVerlet(const Params& p)
      : check_every_(uint64_t(p.integer("check_every"))), max_speed_(p.real("max_speed")) {}
  EngineKind kind() const override { return EngineKind::Integrator; }

  void setup(Simulation& sim) override {
    auto& e = sim.scene.energy;
    translational_ = e.channel("kinetic.translational", EnergyKind::Kinetic);
    rotational_ = e.channel("kinetic.rotational", EnergyKind::Kinetic);
  }

  void begin_step(Simulation&) override {
    closing_now_ = closing_kick_pending_;
    closing_kick_pending_ = false;
  }

  void move_piece(Simulation& sim, int, long b, long e) override {
    auto& p = sim.scene.particles;
    const double dt = sim.scene.dt;
    auto* const pass = closing_now_ ? kick_drift_rotate<true> : kick_drift_rotate<false>;
    const long large_turns = pass(b, e, dt, p.pos[0].data(), p.vel[0].data(), p.angvel[0].data(),
                                  p.orient[0].coeffs().data(), p.force[0].data(), p.torque[0].data(),
                                  p.mass.data(), p.inertia.data());
    if (large_turns == 0) return;
    // The rare large turns, exactly.
    for (long i = b; i < e; ++i) {
      const double wn = p.angvel[i].norm(), ha = 0.5 * wn * dt;
      if (!(ha >= 0.01)) continue;
      const double sa = std::sin(ha) / wn;
      const Quat turn(std::cos(ha), sa * p.angvel[i].x(), sa * p.angvel[i].y(), sa * p.angvel[i].z());
      Quat qn = turn * p.orient[i];
      qn.coeffs() *= 1 / qn.coeffs().norm();
      p.orient[i] = qn;
    }
  }

  void step(Simulation& sim) override {
    if (sim.step_unobserved()) closing_kick_pending_ = true;
    else closing_kick(sim);
    sim.scene.time += sim.scene.dt;
    ++sim.scene.step;
    if (check_every_ && sim.scene.step % check_every_ == 0) check_finite(sim);
  }

  void settle(Simulation& sim) override {
    if (!closing_kick_pending_) return;
    closing_kick_pending_ = false;
    closing_kick(sim);
  }

  void measure_energy(const Simulation& sim, EnergyLedger& e) const override {
    const auto& p = sim.scene.particles;
    double t = 0, r = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      t += 0.5 * p.mass[i] * p.vel[i].squaredNorm();
      r += 0.5 * p.inertia[i] * p.angvel[i].squaredNorm();
    }
    e.book(translational_, t);
    e.book(rotational_, r);
  }

 private:
  // The second half kick, with the forces just evaluated.
  void closing_kick(Simulation& sim) {
    auto& p = sim.scene.particles;
    const double h = 0.5 * sim.scene.dt;
    const long n = long(p.size());
    auto piece = [&](long b, long e) {
      kick(b, e, h, p.vel[0].data(), p.angvel[0].data(), p.force[0].data(), p.torque[0].data(),
           p.mass.data(), p.inertia.data());
    };
    parallel_pieces(n, kParallelMin, [&](int, long b, long e) { piece(b, e); }, &sim.scene.particle_cuts);
  }

  // A NaN or infinity, or a grain faster than max_speed (an exploding energy stays finite for
  // a long time), stops the run naming the step and the particle.
  void check_finite(const Simulation& sim) const {
    const auto& p = sim.scene.particles;
    const double limit2 = max_speed_ > 0 ? max_speed_ * max_speed_ : HUGE_VAL;
    for (size_t i = 0; i < p.size(); ++i) {
      const bool finite = p.pos[i].allFinite() && p.vel[i].allFinite() && p.angvel[i].allFinite();
      if (finite && p.vel[i].squaredNorm() <= limit2) continue;
      const std::string at = " particle " + std::to_string(i) + " at step " +
                             std::to_string(sim.scene.step) + " (t = " +
                             format_number(sim.scene.time) + " s)";
      if (!finite)
        throw Error("non-finite state of" + at, "integrator.velocity_verlet",
                    "coincident grains or a time step too large for the forces");
      throw Error("speed " + format_number(p.vel[i].norm()) + " m/s above max_speed = " +
                      format_number(max_speed_) + " m/s:" + at,
                  "integrator.velocity_verlet",
                  "the energy is exploding: is dt above the stability limit? raise max_speed if the speed is real");
    }
  }
  uint64_t check_every_;
  double max_speed_;
  bool closing_kick_pending_ = false;
  bool closing_now_ = false;  // this step's move_piece makes the pending closing kick too
  size_t translational_ = 0, rotational_ = 0;
};

const Registrar reg{EnginePlugin{
    "integrator.velocity_verlet", EngineKind::Integrator,
    "Velocity Verlet (second order, symplectic for conservative forces) for the translation "
    "and rotation of spheres; checks for non-finite states.",
    {integer("check_every", 100, 0, 1e9,
             "steps between checks for NaN/infinite states and runaway speeds (0: never)"),
     real("max_speed", "m/s", 1e4, 0, 1e8,
          "a grain faster than this stops the run as an exploding energy (0: no limit)")},
    [](const Params& p) { return std::make_unique<VelocityVerlet>(p); }}};

}  // namespace
}  // namespace agglo
