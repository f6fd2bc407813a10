#pragma once
// The common case of a contact evaluation of law.adhesive_friction, vectorised over a batch of
// contacts: a contact that was bonded and stays bonded, whose springs all stay within their
// limits (no pointer correction, no twisting slip) and whose JKR solve converges within two
// Newton steps from its warm start. That is nearly every contact in nearly every step, and it is
// straight-line arithmetic, so it runs as one `omp simd` loop over structure-of-arrays lanes.
// A lane that leaves the common case (not bonded, breaking, yielding, a slow or odd solve, a
// NaN) is marked not `ok`; the caller evaluates that contact with the general scalar code,
// from the untouched state. The arithmetic is the scalar code's, term for term, so the two
// paths agree to round-off.
#include <cstdint>

namespace agglo::adhesive {

// Contacts per batch: 64 lanes of ~55 doubles stay in L1.
constexpr int kBatch = 64;
// Newton steps tried in the batch (kNewton = 4): from the warm start two converge for a
// resting contact; a contact hit at tens of m/s moves by a good part of delta0 in one step and
// needs more.

// Per-lane inputs, gathered from the particles and the contact state.
struct BatchIn {
  alignas(64) double dx[kBatch], dy[kBatch], dz[kBatch];  // pos_i - pos_j
  alignas(64) double vx[kBatch], vy[kBatch], vz[kBatch];  // vel_i - vel_j (half step)
  alignas(64) double ax[kBatch], ay[kBatch], az[kBatch];  // acc_i - acc_j (previous forces)
  alignas(64) double wix[kBatch], wiy[kBatch], wiz[kBatch], wjx[kBatch], wjy[kBatch], wjz[kBatch];
  alignas(64) double qiw[kBatch], qix[kBatch], qiy[kBatch], qiz[kBatch];
  alignas(64) double qjw[kBatch], qjx[kBatch], qjy[kBatch], qjz[kBatch];
  alignas(64) double nix[kBatch], niy[kBatch], niz[kBatch];  // body-frame pointers
  alignas(64) double njx[kBatch], njy[kBatch], njz[kBatch];
  alignas(64) double sx[kBatch], phi[kBatch], fvis[kBatch];  // warm start, twist, viscous force
  alignas(64) double bonded[kBatch];                          // 1: bonded before this evaluation
};

// Per-lane results (meaningful where ok[l] != 0).
struct BatchOut {
  alignas(64) double xix[kBatch], xiy[kBatch], xiz[kBatch];
  alignas(64) double zx[kBatch], zy[kBatch], zz[kBatch];
  alignas(64) double fx[kBatch], fy[kBatch], fz[kBatch];  // conservative force on i
  alignas(64) double tix[kBatch], tiy[kBatch], tiz[kBatch], tjx[kBatch], tjy[kBatch], tjz[kBatch];
  alignas(64) double sx[kBatch], phi[kBatch], fvis[kBatch];
  alignas(64) double ftx[kBatch], fty[kBatch], ftz[kBatch];  // total force on i (with viscous)
  alignas(64) double ok[kBatch];
};

// Constants of the batch: one material, one radius (the vector path is for monodisperse
// scenes), and the step's time constants.
struct BatchConst {
  double r, sum_r, R;                    // grain radius, 2r, reduced radius
  double delta0, delta_c, Fc, a0;        // JKR
  double s_min, rhs_min, tol;            // Newton: breaking point, tolerance
  double kr, ks, kt, cv;                 // springs, viscous coefficient
  double xi_lim2, zeta_lim2, phi_crit;   // squared limits (with the 1e-12 margin), twist limit
  double tau, h;                         // elapsed time since the last evaluation, dt/2
};

// Plain values (no lambdas capturing by reference, no Eigen, no structs of bools): what
// `omp simd` vectorises.
struct V3 {
  double x, y, z;
};
// q v q^-1 for a unit quaternion (t = 2 q.vec x v, v' = v + w t + q.vec x t).
[[gnu::always_inline]] inline V3 rotate(double qw, double qx, double qy, double qz, double vx,
                                        double vy, double vz) {
  const double tx = 2 * (qy * vz - qz * vy);
  const double ty = 2 * (qz * vx - qx * vz);
  const double tz = 2 * (qx * vy - qy * vx);
  return {vx + qw * tx + (qy * tz - qz * ty), vy + qw * ty + (qz * tx - qx * tz),
          vz + qw * tz + (qx * ty - qy * tx)};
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

// Evaluates lanes [0, n); returns the viscous work booked by the ok lanes.
template <bool Rolling, bool Sliding, bool Twisting, bool Viscous>
double evaluate_batch(const BatchConst& constants, const BatchIn& in, BatchOut& out, int n) {
  const BatchConst c = constants;  // a local copy: the stores to `out` cannot alias it
  double dis_v = 0;
#pragma omp simd reduction(+ : dis_v)
  for (int l = 0; l < n; ++l) {
    const double dx = in.dx[l], dy = in.dy[l], dz = in.dz[l];
    const double dist = __builtin_sqrt(dx * dx + dy * dy + dz * dz);
    const double delta = c.sum_r - dist;
    const double inv_dist = 1 / dist;
    const double nx = dx * inv_dist, ny = dy * inv_dist, nz = dz * inv_dist;
    bool ok = (in.bonded[l] != 0) & (delta >= -c.delta_c);

    // JKR: Newton on f(s) = 3 s^4 - 2 s - delta/delta0 from the warm start
    // (jkr::Contact::solve_s_warm, without its rare branches).
    const double rhs = delta / c.delta0;
    ok = ok & (rhs > c.rhs_min);
    // Four steps, all computed (lanes take the first that converged); conv: converged after
    // the step (solve_s_warm's rule); good: the scalar solve would not clamp, nor restart from
    // a safe bound (left of the root with a small slope).
    const double s0 = in.sx[l];
    double fp0, fp1, fp2, fp3;
    const double s1 = newton_step(s0, rhs, fp0), s2 = newton_step(s1, rhs, fp1);
    const double s3 = newton_step(s2, rhs, fp2), s4 = newton_step(s3, rhs, fp3);
    const bool restart = (3 * s0 * s0 * s0 * s0 - 2 * s0 - rhs < 0) & (fp0 < 1);
    const bool c1 = converged(s0, s1, fp0, c.tol), c2 = converged(s1, s2, fp1, c.tol);
    const bool c3 = converged(s2, s3, fp2, c.tol), c4 = converged(s3, s4, fp3, c.tol);
    const bool g1 = (fp0 > 0) & (s1 >= c.s_min), g2 = (fp1 > 0) & (s2 >= c.s_min);
    const bool g3 = (fp2 > 0) & (s3 >= c.s_min), g4 = (fp3 > 0) & (s4 >= c.s_min);
    ok = ok & !restart & g1 & (c1 | (g2 & (c2 | (g3 & (c3 | (g4 & c4))))));
    const double s = c1 ? s1 : c2 ? s2 : c3 ? s3 : s4;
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

    if constexpr (Rolling || Sliding) {
      // Lab-frame pointers.
      const V3 pi = rotate(in.qiw[l], in.qix[l], in.qiy[l], in.qiz[l], in.nix[l], in.niy[l], in.niz[l]);
      const V3 pj = rotate(in.qjw[l], in.qjx[l], in.qjy[l], in.qjz[l], in.njx[l], in.njy[l], in.njz[l]);
      const double nix = pi.x, niy = pi.y, niz = pi.z, njx = pj.x, njy = pj.y, njz = pj.z;
      double wix = 0, wiy = 0, wiz = 0, wjx = 0, wjy = 0, wjz = 0;
      if constexpr (Rolling) {
        const double xx = c.R * (nix + njx), xy = c.R * (niy + njy), xz = c.R * (niz + njz);
        ok = ok & (xx * xx + xy * xy + xz * xz <= c.xi_lim2);
        out.xix[l] = xx, out.xiy[l] = xy, out.xiz[l] = xz;
        const double k = c.kr * c.R;
        wix = k * xx, wiy = k * xy, wiz = k * xz;
        wjx = wix, wjy = wiy, wjz = wiz;
      }
      if constexpr (Sliding) {
        const double z0x = c.r * nix - c.r * njx + c.sum_r * nx;
        const double z0y = c.r * niy - c.r * njy + c.sum_r * ny;
        const double z0z = c.r * niz - c.r * njz + c.sum_r * nz;
        const double z0n = z0x * nx + z0y * ny + z0z * nz;
        const double zx = z0x - z0n * nx, zy = z0y - z0n * ny, zz = z0z - z0n * nz;
        ok = ok & (zx * zx + zy * zy + zz * zz <= c.zeta_lim2);
        out.zx[l] = zx, out.zy[l] = zy, out.zz[l] = zz;
        // Exact gradient of U_s = k_s |zeta|^2 / 2.
        const double g = c.ks * (c.sum_r - z0n) * inv_dist;
        fx -= g * zx, fy -= g * zy, fz -= g * zz;
        const double k = c.ks * c.r;
        wix += k * zx, wiy += k * zy, wiz += k * zz;
        wjx -= k * zx, wjy -= k * zy, wjz -= k * zz;
      }
      // t_i = w_i x n_i, t_j = w_j x n_j.
      tix = wiy * niz - wiz * niy, tiy = wiz * nix - wix * niz, tiz = wix * niy - wiy * nix;
      tjx = wjy * njz - wjz * njy, tjy = wjz * njx - wjx * njz, tjz = wjx * njy - wjy * njx;
    }
    if constexpr (Twisting) {
      const double wn = (in.wix[l] - in.wjx[l]) * nx + (in.wiy[l] - in.wjy[l]) * ny +
                        (in.wiz[l] - in.wjz[l]) * nz;
      const double phi = in.phi[l] + c.tau * wn;
      ok = ok & (__builtin_fabs(phi) <= c.phi_crit);
      const double k = c.kt * phi;
      tix -= k * nx, tiy -= k * ny, tiz -= k * nz;
      tjx += k * nx, tjy += k * ny, tjz += k * nz;
      out.phi[l] = phi;
    }
    out.fx[l] = fx, out.fy[l] = fy, out.fz[l] = fz;
    out.tix[l] = tix, out.tiy[l] = tiy, out.tiz[l] = tiz;
    out.tjx[l] = tjx, out.tjy[l] = tjy, out.tjz[l] = tjz;
    out.sx[l] = s;
    out.fvis[l] = fvis;
    out.ftx[l] = fx + fvis * nx, out.fty[l] = fy + fvis * ny, out.ftz[l] = fz + fvis * nz;
    if constexpr (Viscous) {
      // Booked only here, once ok is final: a lane that is not ok is booked by the scalar code.
      const double rate_half = -(nx * vx + ny * vy + nz * vz);
      const double w = 0.5 * c.tau * (in.fvis[l] + fvis) * rate_half;
      dis_v += ok ? w : 0.0;
    }
    out.ok[l] = ok ? 1.0 : 0.0;
  }
  return dis_v;
}

}  // namespace agglo::adhesive
