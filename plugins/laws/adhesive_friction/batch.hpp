#pragma once
// The common cases of a contact evaluation of law.adhesive_friction, vectorised over a batch
// of contacts: a contact that was bonded and stays bonded and whose JKR solve converges within
// four Newton steps from its warm start. That is nearly every contact in nearly every step, and
// it is straight-line arithmetic, so it runs as one `omp simd` loop over structure-of-arrays
// lanes. It comes in two variants:
//  - the plain one, for springs that stay within their limits (a twisting slip is a blend): a
//    lane whose rolling or sliding spring yields is marked `slip`;
//  - the one with pointer corrections (Corrections = true), which the caller runs on a batch of
//    only such lanes: up to four correction passes, each a blend, as the scalar loop does them.
// A lane that leaves both (not bonded, breaking, a slow or odd solve, a NaN) is not `ok`; the
// caller evaluates that contact with the general scalar code (scalar_pair.hpp) from the
// untouched state. The arithmetic is the scalar code's, term for term, so the paths agree to
// round-off.
#include <cstdint>

#include "plugins/laws/adhesive_friction/energy_sums.hpp"

namespace agglo::adhesive {

// Contacts per batch: 64 lanes of ~60 doubles (~70 with the corrections' scratch) stay in L1.
constexpr int kBatch = 64;

// Per-lane inputs, gathered from the particles and the contact state.
struct BatchIn {
  alignas(64) double dx[kBatch], dy[kBatch], dz[kBatch];  // pos_i - pos_j
  alignas(64) double vx[kBatch], vy[kBatch], vz[kBatch];  // vel_i - vel_j (half step)
  alignas(64) double ax[kBatch], ay[kBatch], az[kBatch];  // a_i - a_j (previous evaluation's forces)
  alignas(64) double wx[kBatch], wy[kBatch], wz[kBatch];  // angvel_i - angvel_j
  alignas(64) double qiw[kBatch], qix[kBatch], qiy[kBatch], qiz[kBatch];
  alignas(64) double qjw[kBatch], qjx[kBatch], qjy[kBatch], qjz[kBatch];
  alignas(64) double nix[kBatch], niy[kBatch], niz[kBatch];  // body-frame pointers
  alignas(64) double njx[kBatch], njy[kBatch], njz[kBatch];
  alignas(64) double sx[kBatch], phi[kBatch], fvis[kBatch];  // warm start, twist, viscous force
  alignas(64) double bonded[kBatch];                          // 1: bonded before this evaluation
  // Corrections only: each grain's spin, to undo the last turn (the springs of the last
  // evaluation, for the slip work).
  alignas(64) double wix[kBatch], wiy[kBatch], wiz[kBatch], wjx[kBatch], wjy[kBatch], wjz[kBatch];
};

// Per-lane results (meaningful where ok[l] != 0).
struct BatchOut {
  alignas(64) double tix[kBatch], tiy[kBatch], tiz[kBatch], tjx[kBatch], tjy[kBatch], tjz[kBatch];
  alignas(64) double sx[kBatch], phi[kBatch], fvis[kBatch];
  alignas(64) double ftx[kBatch], fty[kBatch], ftz[kBatch];  // total force on i (with viscous)
  alignas(64) double ok[kBatch];
  alignas(64) double slip[kBatch];  // plain variant: ok but for a yielding rolling or sliding spring
  // Corrections only: whether the pointers moved, and then their new body-frame values.
  alignas(64) double moved[kBatch];
  alignas(64) double nix[kBatch], niy[kBatch], niz[kBatch], njx[kBatch], njy[kBatch], njz[kBatch];
};

// Constants of the batch: one material, one radius (the vector path is for monodisperse
// scenes), and the step's time constants.
struct BatchConst {
  double r, sum_r, R;                    // grain radius, 2r, reduced radius
  double delta0, delta_c, Fc, a0;        // JKR
  double s_min, rhs_min, tol;            // Newton: breaking point, tolerance
  double kr, ks, kt, cv;                 // springs, viscous coefficient
  double xi_lim2, zeta_lim2, phi_crit;   // squared yield thresholds (1e-12 margin), twist limit
  double xi_crit, zeta_crit;             // rolling and sliding limits
  double tau, h;                         // elapsed time since the last evaluation, dt/2
  double per_joule;                      // energy quanta per joule (energy_sums.hpp)
};

// Plain values (no lambdas capturing by reference, no Eigen, no structs of bools, no struct
// assigned twice): what `omp simd` vectorises.
struct V3 {
  double x, y, z;
};
[[gnu::always_inline]] inline V3 operator+(const V3& a, const V3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
[[gnu::always_inline]] inline V3 operator-(const V3& a, const V3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
[[gnu::always_inline]] inline V3 operator*(double k, const V3& a) { return {k * a.x, k * a.y, k * a.z}; }
[[gnu::always_inline]] inline double dot(const V3& a, const V3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

// q v q^-1 for a unit quaternion (t = 2 q.vec x v, v' = v + w t + q.vec x t).
[[gnu::always_inline]] inline V3 rotate(double qw, double qx, double qy, double qz, const V3& v) {
  const double tx = 2 * (qy * v.z - qz * v.y);
  const double ty = 2 * (qz * v.x - qx * v.z);
  const double tz = 2 * (qx * v.y - qy * v.x);
  return {v.x + qw * tx + (qy * tz - qz * ty), v.y + qw * ty + (qz * tx - qx * tz),
          v.z + qw * tz + (qx * ty - qy * tx)};
}

// Sliding displacement of the pointers a, b before projection: r a - r b + 2r n; its part in
// the tangent plane is the spring's zeta.
[[gnu::always_inline]] inline V3 sliding0(const BatchConst& c, const V3& n, const V3& a, const V3& b) {
  return c.r * a - c.r * b + c.sum_r * n;
}
[[gnu::always_inline]] inline V3 tangential(const V3& v, const V3& n) { return v - dot(v, n) * n; }

[[gnu::always_inline]] inline V3 unit(const V3& v) { return (1 / __builtin_sqrt(dot(v, v))) * v; }
[[gnu::always_inline]] inline V3 cross(const V3& a, const V3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

// Whether the turn |w| tau is small enough (< 0.02 rad, as velocity Verlet's series) for
// turned_back's series to be exact to round-off.
[[gnu::always_inline]] inline bool small_turn(const V3& w, double tau) { return dot(w, w) * tau * tau < 4e-4; }
// v turned back by |w| tau about w: v - sin(t)/|w| (w x v) + (1 - cos t)/|w|^2 w x (w x v),
// t = |w| tau, the two ratios by their series (no division, and w = 0 needs no test).
[[gnu::always_inline]] inline V3 turned_back(const V3& v, const V3& w, double tau) {
  const double t2 = dot(w, w) * tau * tau;
  const double s1 = tau * (1 - t2 / 6 * (1 - t2 / 20 * (1 - t2 / 42)));
  const double c1 = 0.5 * tau * tau * (1 - t2 / 12 * (1 - t2 / 30 * (1 - t2 / 56)));
  const V3 wv = cross(w, v);
  return v - s1 * wv + c1 * cross(w, wv);
}
// m ? u : v, component by component (a struct-valued ?: stops the vectorisation).
[[gnu::always_inline]] inline V3 pick(bool m, const V3& u, const V3& v) {
  return {m ? u.x : v.x, m ? u.y : v.y, m ? u.z : v.z};
}

// Lab-frame pointers a, b of a lane during its pointer corrections, and whether the last pass
// moved them (> 0) or not (0). Flat doubles, passed by value: a struct of structs, or one bound
// to a reference, becomes a per-lane array in memory and stops the vectorisation.
struct Pointers {
  double ax, ay, az, bx, by, bz, moved;
};
[[gnu::always_inline]] inline Pointers pointers(const V3& a, const V3& b, double moved) {
  return {a.x, a.y, a.z, b.x, b.y, b.z, moved};
}
// The sliding correction of one pass (scalar_pair.hpp): where |zeta| exceeds its limit, both
// pointers move oppositely (keeping xi) so that |zeta| = zeta_crit.
[[gnu::always_inline]] inline Pointers slide(const BatchConst& c, const V3& n, Pointers p, bool active) {
  const V3 a{p.ax, p.ay, p.az}, b{p.bx, p.by, p.bz};
  const V3 zeta = tangential(sliding0(c, n, a, b), n);
  const double zn2 = dot(zeta, zeta);
  const bool yield = active & (zn2 > c.zeta_lim2);
  const V3 e = ((1 - c.zeta_crit / __builtin_sqrt(zn2)) / c.sum_r) * zeta;
  return pointers(pick(yield, unit(a - e), a), pick(yield, unit(b + e), b), yield ? 1.0 : 0.0);
}
// The rolling correction of one pass: where |xi| exceeds its limit, the pointers move by
// -e/r each (keeping zeta) so that |xi| = xi_crit.
[[gnu::always_inline]] inline Pointers roll(const BatchConst& c, Pointers p, bool active) {
  const V3 a{p.ax, p.ay, p.az}, b{p.bx, p.by, p.bz};
  const V3 xi = c.R * (a + b);
  const double xn2 = dot(xi, xi);
  const bool yield = active & (xn2 > c.xi_lim2);
  const V3 e = (1 - c.xi_crit / __builtin_sqrt(xn2)) * xi;
  const V3 er{e.x / c.r, e.y / c.r, e.z / c.r};
  return pointers(pick(yield, unit(a - er), a), pick(yield, unit(b - er), b), yield ? 1.0 : 0.0);
}
// One correction pass, sliding then rolling, on a lane still `active` (the previous pass moved
// its pointers); inactive lanes keep theirs.
// (if constexpr, not ?: : a struct-valued ?: is control flow to the vectoriser, even with a
// constant condition.)
template <bool Rolling, bool Sliding>
[[gnu::always_inline]] inline Pointers correct(const BatchConst& c, const V3& n, Pointers p) {
  const bool active = p.moved != 0;
  if constexpr (Rolling && Sliding) {
    const Pointers s = slide(c, n, p, active);
    const Pointers r = roll(c, s, active);
    return {r.ax, r.ay, r.az, r.bx, r.by, r.bz, s.moved + r.moved};
  } else if constexpr (Sliding) {
    return slide(c, n, p, active);
  } else {
    return roll(c, p, active);
  }
}
// One Newton step on f(s) = 3 s^4 - 2 s - rhs; fp: f'(s).
[[gnu::always_inline]] inline double newton_step(double s, double rhs, double& fp) {
  const double f = 3 * s * s * s * s - 2 * s - rhs;
  fp = 12 * s * s * s - 2;
  return s - f / fp;
}

// Whether the step s -> sn met solve_s_warm's stopping rule.
[[gnu::always_inline]] inline bool converged(double s, double sn, double fp, double tol) {
  const double ds = s - sn;
  return bool((__builtin_fabs(ds) <= tol * sn) | (18 * s * s * ds * ds <= 1e-4 * tol * sn * fp));
}

// Evaluates lanes [0, N) of the batch's arrays (the caller pads a short batch with lanes that
// are not bonded): with a fixed count every lane runs the same vector code, so a contact's
// result does not depend on its position in the pair list (an epilogue for a remainder would
// round differently, and a restart, whose list differs, would not continue bit for bit). The
// plain variant takes kBatch lanes; the corrections variant fewer, always the same number
// (its batches hold only the few yielding contacts of a block). Returns the slip and viscous
// work booked by the ok lanes, in quanta (energy_sums.hpp); a lane whose work would not fit
// below 2^51 quanta (2^11 energy units in one step) is left to the scalar code.
template <bool Rolling, bool Sliding, bool Twisting, bool Viscous, bool Corrections, int N = kBatch>
BatchQuanta evaluate_batch(const BatchConst& constants, const BatchIn& in, BatchOut& out) {
  static_assert(N > 0 && N <= kBatch && N % 8 == 0, "whole vectors of a batch's lanes");
  const BatchConst c = constants;  // a local copy: the stores to `out` cannot alias it
  // Corrections: the corrected lab-frame pointers first, one pass per loop (inside the main
  // loop, or four passes in one loop, GCC 12 gives up on vectorising).
  alignas(64) double pax[N], pay[N], paz[N], pbx[N], pby[N], pbz[N];
  alignas(64) double pmoved[N], pfirst[N], ux[N], uy[N], uz[N];  // n
  if constexpr (Corrections && (Rolling || Sliding)) {
#pragma omp simd
    for (int l = 0; l < N; ++l) {
      const double dx = in.dx[l], dy = in.dy[l], dz = in.dz[l];
      const double inv_dist = 1 / __builtin_sqrt(dx * dx + dy * dy + dz * dz);
      ux[l] = dx * inv_dist, uy[l] = dy * inv_dist, uz[l] = dz * inv_dist;
      const V3 a = rotate(in.qiw[l], in.qix[l], in.qiy[l], in.qiz[l], {in.nix[l], in.niy[l], in.niz[l]});
      const V3 b = rotate(in.qjw[l], in.qjx[l], in.qjy[l], in.qjz[l], {in.njx[l], in.njy[l], in.njz[l]});
      pax[l] = a.x, pay[l] = a.y, paz[l] = a.z, pbx[l] = b.x, pby[l] = b.y, pbz[l] = b.z;
      pmoved[l] = 1;
    }
    for (int pass = 0; pass < 4; ++pass) {
#pragma omp simd
      for (int l = 0; l < N; ++l) {
        const Pointers p = correct<Rolling, Sliding>(
            c, {ux[l], uy[l], uz[l]}, {pax[l], pay[l], paz[l], pbx[l], pby[l], pbz[l], pmoved[l]});
        pax[l] = p.ax, pay[l] = p.ay, paz[l] = p.az, pbx[l] = p.bx, pby[l] = p.by, pbz[l] = p.bz;
        pmoved[l] = p.moved;
        if (pass == 0) pfirst[l] = p.moved;
      }
    }
  }
  // JKR: Newton on f(s) = 3 s^4 - 2 s - delta/delta0 from the warm start
  // (jkr::Contact::solve_s_warm, without its rare branches), before the main loop: from the
  // warm start two steps converge for nearly every contact, and the batches that need no more
  // skip the other two (each step has a division). One hit at tens of m/s moves by a good
  // part of delta0 in a step and needs up to four; a lane takes the first step that
  // converged, so the result does not depend on whether the batch computed all four.
  // conv: converged after the step (solve_s_warm's rule); good: the scalar solve would not
  // clamp, nor restart from a safe bound (left of the root with a small slope).
  alignas(64) double dist_of[N], s_of[N], solved[N];
  int more = 0;
#pragma omp simd reduction(| : more)
  for (int l = 0; l < N; ++l) {
    const double dx = in.dx[l], dy = in.dy[l], dz = in.dz[l];
    const double dist = __builtin_sqrt(dx * dx + dy * dy + dz * dz);
    const double delta = c.sum_r - dist;
    const double rhs = delta / c.delta0;
    const double s0 = in.sx[l];
    double fp0, fp1;
    const double s1 = newton_step(s0, rhs, fp0), s2 = newton_step(s1, rhs, fp1);
    const bool restart = (3 * s0 * s0 * s0 * s0 - 2 * s0 - rhs < 0) & (fp0 < 1);
    const bool c1 = converged(s0, s1, fp0, c.tol), c2 = converged(s1, s2, fp1, c.tol);
    const bool g1 = (fp0 > 0) & (s1 >= c.s_min), g2 = (fp1 > 0) & (s2 >= c.s_min);
    const bool base = (in.bonded[l] != 0) & (delta >= -c.delta_c) & (rhs > c.rhs_min) & !restart & g1;
    dist_of[l] = dist;
    s_of[l] = c1 ? s1 : s2;
    solved[l] = base & (c1 | (g2 & c2)) ? 1.0 : 0.0;
    more |= int(base & g2 & !c1 & !c2);
  }
  if (more) {
#pragma omp simd
    for (int l = 0; l < N; ++l) {
      const double delta = c.sum_r - dist_of[l];
      const double rhs = delta / c.delta0;
      const double s0 = in.sx[l];
      double fp0, fp1, fp2, fp3;
      const double s1 = newton_step(s0, rhs, fp0), s2 = newton_step(s1, rhs, fp1);
      const double s3 = newton_step(s2, rhs, fp2), s4 = newton_step(s3, rhs, fp3);
      const bool restart = (3 * s0 * s0 * s0 * s0 - 2 * s0 - rhs < 0) & (fp0 < 1);
      const bool c1 = converged(s0, s1, fp0, c.tol), c2 = converged(s1, s2, fp1, c.tol);
      const bool c3 = converged(s2, s3, fp2, c.tol), c4 = converged(s3, s4, fp3, c.tol);
      const bool g1 = (fp0 > 0) & (s1 >= c.s_min), g2 = (fp1 > 0) & (s2 >= c.s_min);
      const bool g3 = (fp2 > 0) & (s3 >= c.s_min), g4 = (fp3 > 0) & (s4 >= c.s_min);
      const bool base = (in.bonded[l] != 0) & (delta >= -c.delta_c) & (rhs > c.rhs_min) & !restart & g1;
      s_of[l] = c1 ? s1 : c2 ? s2 : c3 ? s3 : s4;
      solved[l] = base & (c1 | (g2 & (c2 | (g3 & (c3 | (g4 & c4)))))) ? 1.0 : 0.0;
    }
  }
  int64_t q_r = 0, q_s = 0, q_t = 0, q_v = 0;
#pragma omp simd reduction(+ : q_r, q_s, q_t, q_v)
  for (int l = 0; l < N; ++l) {
    const double dx = in.dx[l], dy = in.dy[l], dz = in.dz[l];
    const double dist = dist_of[l];
    const double inv_dist = 1 / dist;
    const double nx = dx * inv_dist, ny = dy * inv_dist, nz = dz * inv_dist;
    bool ok = solved[l] != 0;
    const double s = s_of[l];
    const double x = s * s;
    const double fjkr = 4 * c.Fc * (x * x * x - x * s);
    const double vx = in.vx[l], vy = in.vy[l], vz = in.vz[l];

    double fvis = 0;
    if constexpr (Viscous) {
      const double ex = vx + c.h * in.ax[l], ey = vy + c.h * in.ay[l], ez = vz + c.h * in.az[l];
      fvis = c.cv * x * c.a0 * -(nx * ex + ny * ey + nz * ez);
    }
    double fx = fjkr * nx, fy = fjkr * ny, fz = fjkr * nz;
    double tix = 0, tiy = 0, tiz = 0, tjx = 0, tjy = 0, tjz = 0;

    double dis_r = 0, dis_s = 0, dis_t = 0, dis_v = 0;  // this lane's slip and viscous work
    if constexpr (Rolling || Sliding) {
      // (Every V3 is const and set once: mutable structs in an omp simd loop become per-lane
      // arrays and are not vectorised.)
      const V3 n{nx, ny, nz};
      // Lab-frame pointers (before any correction).
      const V3 ni0 = rotate(in.qiw[l], in.qix[l], in.qiy[l], in.qiz[l], {in.nix[l], in.niy[l], in.niz[l]});
      const V3 nj0 = rotate(in.qjw[l], in.qjx[l], in.qjy[l], in.qjz[l], {in.njx[l], in.njy[l], in.njz[l]});
      // The pointers, corrected where a spring yields (Corrections: computed above).
      const bool moved = Corrections && pfirst[l] != 0;
      const V3 ni{Corrections ? pax[l] : ni0.x, Corrections ? pay[l] : ni0.y, Corrections ? paz[l] : ni0.z};
      const V3 nj{Corrections ? pbx[l] : nj0.x, Corrections ? pby[l] : nj0.y, Corrections ? pbz[l] : nj0.z};
      // Displacements; z0: sliding displacement before projection onto the tangent plane.
      const V3 z0 = sliding0(c, n, ni, nj), zeta = tangential(z0, n), xi = c.R * (ni + nj);
      if constexpr (!Corrections) {
        // A yielding spring: the lane is for the variant with corrections.
        bool within = true;
        if constexpr (Sliding) within = within & (dot(zeta, zeta) <= c.zeta_lim2);
        if constexpr (Rolling) within = within & (dot(xi, xi) <= c.xi_lim2);
        out.slip[l] = ok & !within ? 1.0 : 0.0;
        ok = ok & within;
      } else {
        // Slip work: the mean spring force over the step times the slip (second order). The
        // springs of the last evaluation from its configuration: the drift and the turns of
        // velocity Verlet's last step undone (scalar_pair.hpp, last_geometry). A turn too large
        // for the series is left to the scalar code.
        const V3 zeta_raw = tangential(sliding0(c, n, ni0, nj0), n), xi_raw = c.R * (ni0 + nj0);
        const V3 wi{in.wix[l], in.wiy[l], in.wiz[l]}, wj{in.wjx[l], in.wjy[l], in.wjz[l]};
        ok = ok & small_turn(wi, c.tau) & small_turn(wj, c.tau);
        const V3 n_last = unit({dx - c.tau * vx, dy - c.tau * vy, dz - c.tau * vz});
        const V3 ni_last = turned_back(ni0, wi, c.tau), nj_last = turned_back(nj0, wj, c.tau);
        const V3 xi_prev = c.R * (ni_last + nj_last);
        const V3 zeta_prev = tangential(sliding0(c, n_last, ni_last, nj_last), n_last);
        if constexpr (Rolling) dis_r = moved ? 0.5 * c.kr * dot(xi_prev + xi, xi_raw - xi) : 0.0;
        if constexpr (Sliding) dis_s = moved ? 0.5 * c.ks * dot(zeta_prev + zeta, zeta_raw - zeta) : 0.0;
        // The new body-frame pointers (conjugate rotations).
        const V3 bi = rotate(in.qiw[l], -in.qix[l], -in.qiy[l], -in.qiz[l], ni);
        const V3 bj = rotate(in.qjw[l], -in.qjx[l], -in.qjy[l], -in.qjz[l], nj);
        out.nix[l] = bi.x, out.niy[l] = bi.y, out.niz[l] = bi.z;
        out.njx[l] = bj.x, out.njy[l] = bj.y, out.njz[l] = bj.z;
        out.moved[l] = moved ? 1.0 : 0.0;
      }
      // Forces and torques: f -= exact gradient of U_s = k_s |zeta|^2 / 2;
      // t_i = (k_r R xi + k_s r zeta) x n_i, t_j = (k_r R xi - k_s r zeta) x n_j.
      const double g = Sliding ? c.ks * (c.sum_r - dot(z0, n)) * inv_dist : 0.0;
      fx -= g * zeta.x, fy -= g * zeta.y, fz -= g * zeta.z;
      const V3 wr = Rolling ? (c.kr * c.R) * xi : V3{};
      const V3 ws = Sliding ? (c.ks * c.r) * zeta : V3{};
      const V3 wi = wr + ws, wj = wr - ws;
      tix = wi.y * ni.z - wi.z * ni.y, tiy = wi.z * ni.x - wi.x * ni.z, tiz = wi.x * ni.y - wi.y * ni.x;
      tjx = wj.y * nj.z - wj.z * nj.y, tjy = wj.z * nj.x - wj.x * nj.z, tjz = wj.x * nj.y - wj.y * nj.x;
    }
    if constexpr (Twisting) {
      const double wn = in.wx[l] * nx + in.wy[l] * ny + in.wz[l] * nz;
      const double phi_raw = in.phi[l] + c.tau * wn;
      // Twisting slip: the angle is held at +-phi_crit.
      const bool twist = __builtin_fabs(phi_raw) > c.phi_crit;
      const double phic = __builtin_copysign(c.phi_crit, phi_raw);
      dis_t = twist ? 0.5 * c.kt * (in.phi[l] + phic) * (phi_raw - phic) : 0.0;
      const double phi = twist ? phic : phi_raw;
      const double k = c.kt * phi;
      tix -= k * nx, tiy -= k * ny, tiz -= k * nz;
      tjx += k * nx, tjy += k * ny, tjz += k * nz;
      out.phi[l] = phi;
    }
    out.tix[l] = tix, out.tiy[l] = tiy, out.tiz[l] = tiz;
    out.tjx[l] = tjx, out.tjy[l] = tjy, out.tjz[l] = tjz;
    out.sx[l] = s;
    out.fvis[l] = fvis;
    out.ftx[l] = fx + fvis * nx, out.fty[l] = fy + fvis * ny, out.ftz[l] = fz + fvis * nz;
    if constexpr (Viscous) {
      const double rate_half = -(nx * vx + ny * vy + nz * vz);
      dis_v = 0.5 * c.tau * (in.fvis[l] + fvis) * rate_half;
    }
    // In quanta, rounded to nearest (adding and subtracting 1.5 * 2^52 does it below 2^51),
    // then booked once ok is final: a lane that is not ok is booked by the scalar code.
    constexpr double kRound = 0x1.8p52, kMax = 0x1p51;
    const double w_r = (dis_r * c.per_joule + kRound) - kRound, w_s = (dis_s * c.per_joule + kRound) - kRound;
    const double w_t = (dis_t * c.per_joule + kRound) - kRound, w_v = (dis_v * c.per_joule + kRound) - kRound;
    ok = ok & (__builtin_fabs(w_r) < kMax) & (__builtin_fabs(w_s) < kMax) & (__builtin_fabs(w_t) < kMax) &
         (__builtin_fabs(w_v) < kMax);
    q_r += ok ? int64_t(w_r) : 0, q_s += ok ? int64_t(w_s) : 0;
    q_t += ok ? int64_t(w_t) : 0, q_v += ok ? int64_t(w_v) : 0;
    out.ok[l] = ok ? 1.0 : 0.0;
    if constexpr (!(Rolling || Sliding)) out.slip[l] = 0.0;
  }
  return {q_r, q_s, q_t, q_v};
}

}  // namespace agglo::adhesive
