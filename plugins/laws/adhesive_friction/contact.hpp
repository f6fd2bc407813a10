#pragma once
// law.adhesive_friction: what the scalar and the vectorised contact evaluations share: the
// per-contact state carried between steps, the per-pair output, a contact's constants.
#include <cmath>
#include <utility>

#include "core/vec.hpp"
#include "plugins/laws/adhesive_friction/jkr.hpp"

namespace agglo::adhesive {

using jkr::kPi;

// Per-contact history (lab-frame vectors refer to the last evaluation). 72 B, since at 10^5
// grains every byte here is read and written once a step: what the configuration determines
// is not kept. The last evaluation's forces and its rolling and sliding displacements
// xi = R (n_i + n_j) and zeta (the tangential part of r_i n_i - r_j n_j + (r_i + r_j) n) are
// rebuilt from the pointers and that evaluation's configuration where they are needed: when a
// contact breaks, when a spring yields (its slip work) and when the energy is measured
// (scalar_pair.hpp, last_geometry; batch.hpp for the vectorised corrections).
struct ContactState {
  Vec3 ni = Vec3::Zero(), nj = Vec3::Zero();      // contact pointers in the body frames of i, j
  double sx = 0;      // sqrt(contact radius / a0): the Newton variable (warm start)
  double phi = 0;     // twisting angle (rad) after correction
  double fvis = 0;    // viscous normal force (N, repulsive > 0)
  // The pair's particles swapped roles (renumbering): i <-> j (n_c, and with it zeta, then
  // change sign when they are next computed; phi keeps its sign).
  void flip() { std::swap(ni, nj); }
};

// What one pair contributes this evaluation: the total force on i (on j: minus it) and the
// torques on i and j (zero for a pair not in contact). Added to the particles in ascending pair
// order, whatever the number of threads (adhesive_friction.cpp, kernel), so the sums are those
// of a serial loop.
struct PairOut {
  Vec3 f, ti, tj;
  void clear() { f.setZero(), ti.setZero(), tj.setZero(); }
};
// Constants of one contact (single material; they depend on the reduced radius only).
struct PairConst {
  jkr::Contact c;
  double u_scale = 0;   // 4 6^{1/3} F_c delta_c
  double kr = 0, ks = 0, kt = 0;
  double xi_crit = 0, zeta_crit = 0, phi_crit = 0;
  double cv = 0;        // viscous coefficient 2 E* T_vis / nu^2 (N s m^-2)
};

struct Material {
  double gamma, young, poisson, t_vis, xi_crit, zeta_crit_override, phi_crit_override;
  double estar, gstar, gtwist;
  double tol;
  PairConst make(double R) const {
    PairConst p;
    p.c = jkr::Contact(R, estar, gamma);
    p.u_scale = 4 * jkr::kCbrt6 * p.c.energy_unit;
    p.kr = 4 * p.c.Fc / R;
    p.ks = 8 * p.c.a0 * gstar;
    p.kt = (16.0 / 3.0) * gtwist * p.c.a0 * p.c.a0 * p.c.a0;
    p.xi_crit = xi_crit;
    p.zeta_crit = zeta_crit_override > 0 ? zeta_crit_override : (2 - poisson) * p.c.a0 / (16 * kPi);
    p.phi_crit = phi_crit_override > 0 ? phi_crit_override : 1 / (16 * kPi);
    p.cv = 2 * estar * t_vis / (poisson * poisson);
    return p;
  }
};

// q v q^-1 for a unit quaternion, inlined (Eigen's formula: t = 2 q.vec x v,
// v' = v + w t + q.vec x t).
[[gnu::always_inline]] inline Vec3 rotate(const Quat& q, const Vec3& v) {
  const double qx = q.x(), qy = q.y(), qz = q.z(), qw = q.w();
  const double tx = 2 * (qy * v.z() - qz * v.y());
  const double ty = 2 * (qz * v.x() - qx * v.z());
  const double tz = 2 * (qx * v.y() - qy * v.x());
  return Vec3(v.x() + qw * tx + (qy * tz - qz * ty), v.y() + qw * ty + (qz * tx - qx * tz),
              v.z() + qw * tz + (qx * ty - qy * tx));
}

// v / |v| with one division (Eigen's normalized() divides each component).
[[gnu::always_inline]] inline Vec3 unit(const Vec3& v) { return v * (1 / std::sqrt(v.squaredNorm())); }

// Stored energy of a contact: U_n(x) + k_r |xi|^2/2 + k_s |zeta|^2/2 + k_t phi^2/2 (the
// enabled springs only), for x = sx^2 and the displacements xi, zeta of the same evaluation.
template <bool Rolling, bool Sliding, bool Twisting>
inline double stored_energy(const PairConst& c, const ContactState& s, const Vec3& xi, const Vec3& zeta) {
  double u = c.c.energy(s.sx * s.sx);
  if constexpr (Rolling) u += 0.5 * c.kr * xi.squaredNorm();
  if constexpr (Sliding) u += 0.5 * c.ks * zeta.squaredNorm();
  if constexpr (Twisting) u += 0.5 * c.kt * s.phi * s.phi;
  return u;
}

}  // namespace agglo::adhesive
