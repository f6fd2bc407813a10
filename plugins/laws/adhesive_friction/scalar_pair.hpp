#pragma once
// law.adhesive_friction: the general evaluation of one contact, in every case: creation,
// breaking, pointer corrections of yielding springs, twisting slip, polydisperse constants.
// The vectorised path (batch.hpp) hands every contact it does not cover to this code.
#include <cmath>
#include <vector>

#include "core/particles.hpp"
#include "core/pairs.hpp"
#include "plugins/laws/adhesive_friction/contact.hpp"
#include "plugins/laws/adhesive_friction/energy_sums.hpp"

namespace agglo::adhesive {

// What one evaluation's pair loop shares.
struct PairLoop {
  Particles& p;
  PairList& pairs;
  BigVector<ContactState>& st;
  const PairConst* mono;     // the constants of a monodisperse scene, else null
  double mono_r;             // and its grains' radius (no read of the radii, which the
                             // vector path never touches and so are rarely in cache)
  const Material* material;  // for a polydisperse pair's constants
  double dt, h, tau, tol;    // step, half step, time since the last evaluation, JKR tolerance
  double per_joule;          // energy quanta per joule (energy_sums.hpp)
  bool first_eval;           // contacts found now are initial bonds (no connection energy)
};

// q turned back by the rotation velocity Verlet applied over tau: by |w| tau about w, w being
// the half-step spin the grain still holds.
inline Quat turned_back(const Quat& q, const Vec3& w, double tau) {
  const double wn = w.norm();
  if (wn == 0) return q;
  const double ha = 0.5 * wn * tau, sa = std::sin(ha) / wn;
  return Quat(std::cos(ha), -sa * w.x(), -sa * w.y(), -sa * w.z()) * q;
}

// A bonded contact's geometry in the configuration of its last evaluation: this one with
// velocity Verlet's last drift (tau v) and turn (|w| tau about w) undone, v and w being the
// half-step velocities the grains still hold (tau = 0: this configuration). ContactState
// keeps only what the configuration does not determine; this rebuilds the rest.
struct Geometry {
  double ri, rj, sum_r, inv_dist;
  Vec3 n;              // unit vector from j to i
  Vec3 ni, nj;         // lab-frame pointers (rolling or sliding only)
  Vec3 xi, zeta;       // rolling and sliding displacements (zero for a disabled spring)
  Vec3 zeta0;          // zeta before its projection onto the tangent plane
};
template <bool Rolling, bool Sliding>
Geometry last_geometry(const PairConst& c, const ContactState& s, const Particles& p, uint32_t i,
                       uint32_t j, double tau) {
  Geometry g;
  g.ri = p.radius[i], g.rj = p.radius[j], g.sum_r = g.ri + g.rj;
  const Vec3 d = (p.pos[i] - tau * p.vel[i]) - (p.pos[j] - tau * p.vel[j]);
  g.inv_dist = 1 / d.norm();
  g.n = d * g.inv_dist;
  g.xi = g.zeta = g.zeta0 = Vec3::Zero();
  if constexpr (Rolling || Sliding) {
    g.ni = rotate(turned_back(p.orient[i], p.angvel[i], tau), s.ni);
    g.nj = rotate(turned_back(p.orient[j], p.angvel[j], tau), s.nj);
    if constexpr (Rolling) g.xi = c.c.R * (g.ni + g.nj);
    if constexpr (Sliding) {
      g.zeta0 = g.ri * g.ni - g.rj * g.nj + g.sum_r * g.n;
      g.zeta = g.zeta0 - g.zeta0.dot(g.n) * g.n;
    }
  }
  return g;
}

// The conservative force on i and the torques on i and j of a contact with state s in geometry
// g: the same terms as evaluate_pair's. Only a breaking contact needs those of its last
// evaluation: keeping them in ContactState would cost 72 B per contact, read and written
// every step.
template <bool Rolling, bool Sliding, bool Twisting>
PairOut spring_forces(const PairConst& c, const ContactState& s, const Geometry& g) {
  PairOut o;
  o.clear();
  o.f = c.c.force(s.sx * s.sx, s.sx) * g.n;
  if constexpr (Rolling || Sliding) {
    Vec3 wi = Vec3::Zero(), wj = Vec3::Zero();
    if constexpr (Rolling) wi = wj = (c.kr * c.c.R) * g.xi;
    if constexpr (Sliding) {
      o.f -= (c.ks * (g.sum_r - g.zeta0.dot(g.n)) * g.inv_dist) * g.zeta;
      wi += (c.ks * g.ri) * g.zeta;
      wj -= (c.ks * g.rj) * g.zeta;
    }
    o.ti = wi.cross(g.ni);
    o.tj = wj.cross(g.nj);
  }
  if constexpr (Twisting) {
    const Vec3 tt = (c.kt * s.phi) * g.n;
    o.ti -= tt;
    o.tj += tt;
  }
  return o;
}

// Evaluates pair k into o (left zero for a pair that is not in contact after the evaluation),
// adding the energies it books to sums.
template <bool Rolling, bool Sliding, bool Twisting, bool Viscous>
void evaluate_pair(const PairLoop& ctx, size_t k, ExactSums& sums, PairConst& scratch, PairOut& o) {
  Particles& p = ctx.p;
  PairList& pairs = ctx.pairs;
  BigVector<ContactState>& st = ctx.st;
  const double dt = ctx.dt, h = ctx.h, tau = ctx.tau, tol = ctx.tol;
  const bool first_eval = ctx.first_eval;
  const uint32_t i = pairs.first[k], j = pairs.second[k];
  const double ri = ctx.mono ? ctx.mono_r : p.radius[i], rj = ctx.mono ? ctx.mono_r : p.radius[j];
  const Vec3 d = p.pos[i] - p.pos[j];
  const double sum_r = ri + rj;
  if (!pairs.bonded[k]) {
    // Clearly apart (the exact test below decides near touching): nothing to do.
    if (d.squaredNorm() > sum_r * sum_r * (1 + 1e-9)) {
      o.clear();
      return;
    }
  }
  // This pair's energies, added to the sums on every way out from here.
  struct Booking {
    PairEnergies e;
    ExactSums& sums;
    double per_joule;
    ~Booking() { sums.add(e, per_joule); }
  } booking{{}, sums, ctx.per_joule};
  double &dis_c = booking.e.connection, &dis_r = booking.e.rolling, &dis_s = booking.e.sliding,
         &dis_t = booking.e.twisting, &dis_v = booking.e.viscous;
  const double dist = d.norm(), delta = sum_r - dist;
  ContactState& s = st[k];
  if (!pairs.bonded[k]) {
    if (delta < 0) {
      o.clear();
      return;
    }
  }
  // Single material: a monodisperse scene uses the constants computed at setup.
  const PairConst& c = ctx.mono ? *ctx.mono : (scratch = ctx.material->make(ri * rj / sum_r), scratch);
  const double inv_dist = 1 / dist;  // one division, then products
  const Vec3 n = d * inv_dist;
  const Vec3 vrel = p.vel[i] - p.vel[j];
  bool created = false;
  if (!pairs.bonded[k]) {
    // Contact creation: pointers at zero tangential displacement.
    s = ContactState{};
    s.ni = rotate(p.orient[i].conjugate(), Vec3(-n));
    s.nj = rotate(p.orient[j].conjugate(), n);
    s.sx = 1.0;
    pairs.bonded[k] = 1;
    created = true;
  } else if (delta < -c.c.delta_c) {
    // Breaking: the stored energy is lost, less the work the contact's last forces did in
    // this step (velocity Verlet applied them for half the step); the viscous force likewise.
    const Geometry last = last_geometry<Rolling, Sliding>(c, s, p, i, j, tau);
    dis_c += stored_energy<Rolling, Sliding, Twisting>(c, s, last.xi, last.zeta);
    if (tau > 0) {
      const PairOut f = spring_forces<Rolling, Sliding, Twisting>(c, s, last);
      dis_c -= 0.5 * tau * (f.f.dot(vrel) + f.ti.dot(p.angvel[i]) + f.tj.dot(p.angvel[j]));
    }
    if constexpr (Viscous) dis_v += 0.5 * tau * s.fvis * (-n.dot(vrel));
    pairs.bonded[k] = 0;
    s = ContactState{};
    o.clear();
    return;
  }

  // Normal: JKR + viscous.
  const double sq = c.c.solve_s_warm(delta, s.sx, tol), x = sq * sq;
  const double fjkr = c.c.force(x, sq);
  double fvis = 0;
  if constexpr (Viscous) {
    // End-of-step estimate of the normal relative velocity (second order).
    const Vec3 vend = vrel + h * (p.prev_force[i] / p.mass[i] - p.prev_force[j] / p.mass[j]);
    fvis = c.cv * x * c.c.a0 * (-n.dot(vend));
    const double rate_half = -n.dot(vrel);
    dis_v += 0.5 * (created ? (first_eval ? 0.0 : dt) : tau) * ((created ? 0.0 : s.fvis) + fvis) * rate_half;
  }
  Vec3 f = fjkr * n, ti = Vec3::Zero(), tj = Vec3::Zero();
  Vec3 xi_now = Vec3::Zero(), zeta_now = Vec3::Zero();  // the springs after this evaluation

  if constexpr (Rolling || Sliding) {
    // The body-frame pointers are unit vectors and a unit quaternion keeps lengths (to
    // round-off, which does not accumulate: they are rotated afresh from the body frame each
    // evaluation and renormalised whenever a correction moves them).
    Vec3 ni = rotate(p.orient[i], s.ni);
    Vec3 nj = rotate(p.orient[j], s.nj);
    auto sliding_disp = [&](const Vec3& a, const Vec3& b, Vec3* zeta0) {
      const Vec3 z0 = ri * a - rj * b + sum_r * n;
      if (zeta0) *zeta0 = z0;
      return Vec3(z0 - z0.dot(n) * n);
    };
    const double R = c.c.R;
    Vec3 zeta_raw = Vec3::Zero(), xi_raw = Vec3::Zero(), zeta0_raw = Vec3::Zero();
    bool moved = false;
    if constexpr (Sliding) zeta_raw = sliding_disp(ni, nj, &zeta0_raw);
    if constexpr (Rolling) xi_raw = R * (ni + nj);
    // Pointer corrections, sliding then rolling. Renormalising the pointers perturbs the
    // displacements at second order, so repeat until both are within their limits (to 1e-12
    // relative; usually one pass, at most a few): a repeated evaluation then changes nothing.
    for (int pass = 0; pass < 4; ++pass) {
      bool again = false;
      if constexpr (Sliding) {
        const Vec3 zeta = pass == 0 ? zeta_raw : sliding_disp(ni, nj, nullptr);
        // Squared norms first: no square root unless the spring yields.
        const double zlim = c.zeta_crit * (1 + 1e-12), zn2 = zeta.squaredNorm();
        if (zn2 > zlim * zlim) [[unlikely]] {
          const double zn = std::sqrt(zn2);
          // Move both pointers oppositely (keeps xi) so that |zeta| = zeta_crit.
          const Vec3 e = (1 - c.zeta_crit / zn) / sum_r * zeta;
          ni = unit(ni - e);
          nj = unit(nj + e);
          moved = again = true;
        }
      }
      if constexpr (Rolling) {
        const Vec3 xi = R * (ni + nj);
        const double xlim = c.xi_crit * (1 + 1e-12), xn2 = xi.squaredNorm();
        if (xn2 > xlim * xlim) [[unlikely]] {
          const double xn = std::sqrt(xn2);
          // Move the pointers by -e/r_i, -e/r_j (keeps zeta) so that |xi| = xi_crit.
          const Vec3 e = (1 - c.xi_crit / xn) * xi;
          ni = unit(ni - e / ri);
          nj = unit(nj - e / rj);
          moved = again = true;
        }
      }
      if (!again) break;
    }
    // The springs of the last evaluation, for the slip work (from the pointers before they
    // move). A contact created now has no earlier springs: its pointers start at rest.
    Geometry last;
    if (moved) {
      last = last_geometry<Rolling, Sliding>(c, s, p, i, j, created ? 0.0 : tau);
      s.ni = rotate(p.orient[i].conjugate(), ni);
      s.nj = rotate(p.orient[j].conjugate(), nj);
    }
    // Torques: t_i = -n_i x (k_r R xi + k_s r_i zeta), t_j = -n_j x (k_r R xi - k_s r_j zeta),
    // one cross product per side.
    Vec3 wi = Vec3::Zero(), wj = Vec3::Zero();
    if constexpr (Rolling) {
      const Vec3 xi = moved ? Vec3(R * (ni + nj)) : xi_raw;
      // Slip work: mean spring force over the step times the slip (second order).
      if (moved) dis_r += 0.5 * c.kr * (last.xi + xi).dot(xi_raw - xi);
      wi = (c.kr * R) * xi;
      wj = wi;
      xi_now = xi;
    }
    if constexpr (Sliding) {
      // Unless a correction moved the pointers, the raw displacement is the final one.
      Vec3 zeta0 = zeta0_raw;
      const Vec3 zeta = moved ? sliding_disp(ni, nj, &zeta0) : zeta_raw;
      if (moved) dis_s += 0.5 * c.ks * (last.zeta + zeta).dot(zeta_raw - zeta);
      // Exact gradient of U_s = k_s |zeta|^2 / 2: conserves angular momentum.
      f -= (c.ks * (sum_r - zeta0.dot(n)) * inv_dist) * zeta;
      wi += (c.ks * ri) * zeta;
      wj -= (c.ks * rj) * zeta;
      zeta_now = zeta;
    }
    ti = wi.cross(ni);
    tj = wj.cross(nj);
  }
  if constexpr (Twisting) {
    // Midpoint rule with the half-step spins: the rotation velocity Verlet actually applied.
    double phi = s.phi + (created ? 0.0 : tau) * (p.angvel[i] - p.angvel[j]).dot(n);
    if (std::abs(phi) > c.phi_crit) {
      const double phic = std::copysign(c.phi_crit, phi);
      dis_t += 0.5 * c.kt * (s.phi + phic) * (phi - phic);
      phi = phic;
    }
    const Vec3 tt = (c.kt * phi) * n;
    ti -= tt;
    tj += tt;
    s.phi = phi;
  }

  if (created && !first_eval) {
    // Connection: -U of the new contact, less the work its forces did in this step (half a
    // step at the end-of-step force). Nominal mean: -U_n(0) = +0.8466 F_c delta_c.
    s.sx = sq;
    dis_c += -stored_energy<Rolling, Sliding, Twisting>(c, s, xi_now, zeta_now) -
             0.5 * dt * (f.dot(vrel) + ti.dot(p.angvel[i]) + tj.dot(p.angvel[j]));
  }
  s.sx = sq;
  s.fvis = fvis;
  o.f = f + fvis * n;
  o.ti = ti;
  o.tj = tj;
}

}  // namespace agglo::adhesive
