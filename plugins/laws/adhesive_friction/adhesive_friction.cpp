// law.adhesive_friction: the contact model of Wada et al. (2007) as used by Arakawa et al.
// (2022, 2023): JKR adhesion with contact hysteresis, Krijt-type viscoelastic normal damping,
// and rolling, sliding and twisting springs with critical displacements (pointer corrections).
// Every joule is booked: stored.* per mechanism, dissipated.* per mechanism. docs/physics.md
// writes out the equations; ../shared/physics-reference.md has the numbers for ice.
//
// Per contact we keep the contact pointers in the two body frames, the contact radius (Newton
// warm start), the twisting angle and the previous evaluation's spring displacements, forces and
// stored energy (for the second-order energy bookings). The sub-model combination is a template
// instantiation chosen once at construction, so a switched-off mechanism costs nothing.
#include <array>
#include <cmath>
#include <omp.h>
#include <cstring>
#include <string>
#include <limits>
#include <utility>

#include "core/error.hpp"
#include "core/registry.hpp"
#include "core/simulation.hpp"
#include "plugins/laws/adhesive_friction/batch.hpp"
#include "plugins/laws/adhesive_friction/jkr.hpp"

namespace agglo {
namespace {

using jkr::kPi;

// Per-contact history (lab-frame vectors refer to the last evaluation).
struct ContactState {
  Vec3 ni = Vec3::Zero(), nj = Vec3::Zero();      // contact pointers in the body frames of i, j
  Vec3 xi = Vec3::Zero(), zeta = Vec3::Zero();    // rolling / sliding displacement after correction
  Vec3 f = Vec3::Zero();                          // conservative force on i (JKR + sliding)
  Vec3 ti = Vec3::Zero(), tj = Vec3::Zero();      // torques on i and j (gathered from here)
  double sx = 0;      // sqrt(contact radius / a0): the Newton variable (warm start)
  double phi = 0;     // twisting angle (rad) after correction
  double fvis = 0;    // viscous normal force (N, repulsive > 0)
  // The stored energy U_n + U_r + U_s + U_t is recomputed from x, xi, zeta, phi where needed
  // (contact breaking, measure_energy): no per-step booking.
  // The pair's particles swapped roles (renumbering): i <-> j, n_c -> -n_c.
  void flip() {
    std::swap(ni, nj);
    std::swap(ti, tj);
    zeta = -zeta;
    f = -f;
  }
};

// What one pair contributes this evaluation: the total force on i (on j: minus it) and the
// torques on i and j (zero for a pair not in contact). Gathered per particle in ascending pair
// order (PairList CSR), so the sums are the same as a serial loop's, whatever the number of
// threads. (A compact array of its own: the gather visits a particle's pairs in scattered
// order, and reading the torques from the much larger ContactState missed the cache.)
struct PairOut {
  Vec3 f, ti, tj;
  void clear() { f.setZero(), ti.setZero(), tj.setZero(); }
};
// Pairs per block of the parallel loop; energies are summed per block, then over blocks in
// order, so the booked energies do not depend on the thread count either.
constexpr size_t kBlock = 512;
// Below this many pairs (particles) a parallel loop costs more in thread wake-ups than it saves.
constexpr size_t kParallelPairs = 4096;
constexpr long kParallelMin = 4096;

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

// Stored energy of a contact from its state: U_n(x) + k_r |xi|^2/2 + k_s |zeta|^2/2 + k_t phi^2/2
// (the enabled springs only).
template <bool Rolling, bool Sliding, bool Twisting>
inline double stored_energy(const PairConst& c, const ContactState& s) {
  double u = c.c.energy(s.sx * s.sx);
  if constexpr (Rolling) u += 0.5 * c.kr * s.xi.squaredNorm();
  if constexpr (Sliding) u += 0.5 * c.ks * s.zeta.squaredNorm();
  if constexpr (Twisting) u += 0.5 * c.kt * s.phi * s.phi;
  return u;
}

class AdhesiveFriction;
using KernelFn = void (*)(AdhesiveFriction&, Simulation&);
template <bool Rolling, bool Sliding, bool Twisting, bool Viscous>
void kernel(AdhesiveFriction& law, Simulation& sim);

class AdhesiveFriction final : public Engine {
 public:
  explicit AdhesiveFriction(const Params& p) {
    m_.gamma = p.real("surface_energy");
    m_.young = p.real("young");
    m_.poisson = p.real("poisson");
    m_.t_vis = p.real("t_vis");
    m_.xi_crit = p.real("xi_crit");
    m_.zeta_crit_override = p.real("zeta_crit");
    m_.phi_crit_override = p.real("phi_crit");
    m_.tol = p.real("jkr_tolerance");
    const double nu = m_.poisson, E = m_.young, G = E / (2 * (1 + nu));
    m_.estar = E / (2 * (1 - nu * nu));
    m_.gstar = G / (2 * (2 - nu));
    const std::string& tw = p.text("twisting_modulus");
    m_.gtwist = tw == "shear" ? G : tw == "sliding_modulus" ? m_.gstar : 0.5 * G;
    const bool friction = p.flag("friction");
    rolling_ = friction && p.flag("rolling");
    sliding_ = friction && p.flag("sliding");
    twisting_ = friction && p.flag("twisting");
    viscous_channel_ = p.flag("viscous");
    viscous_ = viscous_channel_ && m_.t_vis > 0;
    vector_path_ = p.flag("vector_path");
    static const std::array<KernelFn, 16> table = make_table(std::make_index_sequence<16>{});
    kernel_ = table[(rolling_ ? 8 : 0) | (sliding_ ? 4 : 0) | (twisting_ ? 2 : 0) | (viscous_ ? 1 : 0)];
  }
  EngineKind kind() const override { return EngineKind::Law; }

  void setup(Simulation& sim) override {
    auto& e = sim.scene.energy;
    ch_stored_n_ = e.channel("stored.normal", EnergyKind::Stored);
    ch_dis_c_ = e.channel("dissipated.connection", EnergyKind::Dissipated);
    if (rolling_) {
      ch_stored_r_ = e.channel("stored.rolling", EnergyKind::Stored);
      ch_dis_r_ = e.channel("dissipated.rolling", EnergyKind::Dissipated);
    }
    if (sliding_) {
      ch_stored_s_ = e.channel("stored.sliding", EnergyKind::Stored);
      ch_dis_s_ = e.channel("dissipated.sliding", EnergyKind::Dissipated);
    }
    if (twisting_) {
      ch_stored_t_ = e.channel("stored.twisting", EnergyKind::Stored);
      ch_dis_t_ = e.channel("dissipated.twisting", EnergyKind::Dissipated);
    }
    if (viscous_channel_) ch_dis_v_ = e.channel("dissipated.viscous", EnergyKind::Dissipated);
    refresh_radii(sim.scene.particles);
  }

  void begin_step(Simulation& sim) override {
    begun_ = true;  // the integrator is about to move the particles by one step of dt
    if (!viscous_) return;
    // Forces of the previous evaluation, for the end-of-step velocity estimate of dδ/dt.
    const auto& p = sim.scene.particles;
    acc_.resize(p.size());
    const long n = long(p.size());
#pragma omp parallel for schedule(static) if (n > kParallelMin)
    for (long i = 0; i < n; ++i) acc_[i] = p.force[i] / p.mass[i];
  }

  void step(Simulation& sim) override {
    if (sim.scene.particles.size() != n_seen_) refresh_radii(sim.scene.particles);
    if (viscous_ && acc_.size() != sim.scene.particles.size())
      acc_.assign(sim.scene.particles.size(), Vec3::Zero());
    kernel_(*this, sim);
  }

  void measure_energy(const Simulation& sim, EnergyLedger& e) const override {
    if (n_seen_ == size_t(-1)) return;  // not set up: no channels yet
    const auto& pairs = sim.scene.pairs;
    const auto& p = sim.scene.particles;
    auto& st = const_cast<PairList&>(pairs).state<ContactState>(kKey);
    double un = 0, ur = 0, us = 0, ut = 0;
    for (size_t k = 0; k < pairs.size(); ++k) {
      if (!pairs.bonded[k]) continue;
      const ContactState& s = st[k];
      const PairConst c = consts(p.radius[pairs.first[k]], p.radius[pairs.second[k]]);
      un += c.c.energy(s.sx * s.sx);
      if (rolling_) ur += 0.5 * c.kr * s.xi.squaredNorm();
      if (sliding_) us += 0.5 * c.ks * s.zeta.squaredNorm();
      if (twisting_) ut += 0.5 * c.kt * s.phi * s.phi;
    }
    e.book(ch_stored_n_, un);
    if (rolling_) e.book(ch_stored_r_, ur);
    if (sliding_) e.book(ch_stored_s_, us);
    if (twisting_) e.book(ch_stored_t_, ut);
  }

  double reach() const override { return reach_; }

  // Checkpoints: whether the law has evaluated before (the per-contact state is a plain pair
  // state the core saves bytewise).
  std::string save_state() const override { return std::string(1, evaluated_ ? '1' : '0'); }
  void load_state(const std::string& bytes) override {
    if (bytes.size() != 1) throw Error("bad saved state (" + std::to_string(bytes.size()) + " bytes)", kKey);
    evaluated_ = bytes[0] == '1';
  }

  // Velocity Verlet is stable for omega dt < 2. The fastest pair mode is sliding coupled to
  // rotation, omega^2 = k_s (1/m_i + 1/m_j + r_i^2/I_i + r_j^2/I_j) (= 7 k_s/m for equal
  // spheres); the normal mode is bounded with the Hertz-limit stiffness 2E*a at a = 2 a0. A
  // grain with z neighbours is up to sqrt(z) faster: we take z = 12. Evaluated for a pair of
  // the smallest particles. For ice (r = 0.1 um): 5.02e-11 s = 0.18 t_c.
  double max_stable_dt(const Simulation& sim) const override {
    const auto& p = sim.scene.particles;
    if (p.size() == 0) return 0;
    size_t imin = 0;
    for (size_t i = 1; i < p.size(); ++i)
      if (p.mass[i] < p.mass[imin]) imin = i;
    const double r = p.radius[imin], m = p.mass[imin], I = p.inertia[imin];
    const PairConst c = m_.make(0.5 * r);
    double w2 = 2 * 2 * m_.estar * 2 * c.c.a0 / m;
    if (sliding_) w2 = std::max(w2, c.ks * (2 / m + 2 * r * r / I));
    const double dt_elastic = 2 / std::sqrt(12 * w2);
    if (!viscous_) return dt_elastic;
    // The viscous force is explicit: its damping rate for the pair at a = a0,
    // gamma = c_v a0 (1/m_i + 1/m_j), must stay below gamma dt ~ 1.5 (measured for a pair:
    // stable at 0.005 t_c, unstable at 0.01 t_c for T_vis = 1 ns, docs/accuracy.md §6), with
    // the same sqrt(z = 12) margin. Binds only above T_vis ~ 12 ps (ice, r = 0.1 um).
    const double gamma = c.cv * c.c.a0 * (2 / m);
    return std::min(dt_elastic, 1.5 / (gamma * std::sqrt(12.0)));
  }

  // --- used by the kernels ---
  static constexpr const char* kKey = "law.adhesive_friction";
  PairConst consts(double ri, double rj) const {
    if (mono_ && ri == mono_r_ && rj == mono_r_) return mono_c_;
    return m_.make(ri * rj / (ri + rj));
  }
  Material m_;
  bool mono_ = false;
  bool vector_path_ = true;
  double mono_r_ = 0;
  PairConst mono_c_;
  std::vector<Vec3> acc_;
  std::vector<PairOut> out_;                 // per pair, this evaluation
  std::vector<std::array<double, 5>> dis_;   // per block: connection, rolling, sliding, twisting, viscous
  // Elapsed time since the last evaluation is dt if begin_step() ran in between (a regular
  // step), 0 otherwise (the evaluation of the initial forces in Simulation::setup, a repeated
  // call, the warm-up evaluation after a restart).
  bool evaluated_ = false, begun_ = false;
  size_t ch_stored_n_ = 0, ch_stored_r_ = 0, ch_stored_s_ = 0, ch_stored_t_ = 0;
  size_t ch_dis_c_ = 0, ch_dis_r_ = 0, ch_dis_s_ = 0, ch_dis_t_ = 0, ch_dis_v_ = 0;

 private:
  template <size_t... I>
  static std::array<KernelFn, 16> make_table(std::index_sequence<I...>) {
    return {&kernel<bool(I & 8), bool(I & 4), bool(I & 2), bool(I & 1)>...};
  }
  void refresh_radii(const Particles& p) {
    n_seen_ = p.size();
    mono_ = false;
    reach_ = 0;
    if (p.size() == 0) return;
    double rmin = p.radius[0], rmax = p.radius[0];
    for (double r : p.radius) rmin = std::min(rmin, r), rmax = std::max(rmax, r);
    mono_ = rmin == rmax;
    mono_r_ = rmin;
    mono_c_ = m_.make(0.5 * rmin);
    // delta_c grows like R^{1/3}: the largest pair sets the reach.
    reach_ = 1.01 * m_.make(0.5 * rmax).c.delta_c;
  }
  KernelFn kernel_ = nullptr;
  bool rolling_ = true, sliding_ = true, twisting_ = true, viscous_ = true;
  bool viscous_channel_ = true;
  size_t n_seen_ = size_t(-1);
  double reach_ = 0;
};

// The batch's constants: the monodisperse pair's, the squared spring limits with the scalar
// code's 1e-12 margin, and the step's times.
adhesive::BatchConst batch_constants(const AdhesiveFriction& law, double tau, double h) {
  const PairConst& c = law.mono_c_;
  adhesive::BatchConst b{};
  b.r = law.mono_r_;
  b.sum_r = 2 * law.mono_r_;
  b.R = c.c.R;
  b.delta0 = c.c.delta0;
  b.delta_c = c.c.delta_c;
  b.Fc = c.c.Fc;
  b.a0 = c.c.a0;
  b.s_min = jkr::kSBreak;
  b.rhs_min = jkr::kRhsBreak;
  b.tol = law.m_.tol;
  b.kr = c.kr, b.ks = c.ks, b.kt = c.kt, b.cv = c.cv;
  const double xlim = c.xi_crit * (1 + 1e-12), zlim = c.zeta_crit * (1 + 1e-12);
  b.xi_lim2 = xlim * xlim;
  b.zeta_lim2 = zlim * zlim;
  b.phi_crit = c.phi_crit;
  b.tau = tau;
  b.h = h;
  return b;
}

// Lanes [0, lanes) of a batch from pairs k0, k0 + 1, ...
constexpr size_t kPrefetch = 16;
template <bool Viscous>
void gather_batch(const AdhesiveFriction& law, const Particles& p, const PairList& pairs,
                  const std::vector<ContactState>& st, size_t k0, int lanes, adhesive::BatchIn& in) {
  const size_t m = pairs.size();
  for (int l = 0; l < lanes; ++l) {
    const size_t k = k0 + size_t(l);
    const uint32_t i = pairs.first[k], j = pairs.second[k];
    // The second particles of a pair are scattered (the first ones come in order, which the
    // hardware prefetcher follows): fetch those a few pairs ahead.
    if (k + kPrefetch < m) {
      const uint32_t jn = pairs.second[k + kPrefetch];
      __builtin_prefetch(&p.pos[jn]);
      __builtin_prefetch(&p.vel[jn]);
      __builtin_prefetch(&p.angvel[jn]);
      __builtin_prefetch(&p.orient[jn]);
      if constexpr (Viscous) __builtin_prefetch(&law.acc_[jn]);
    }
    in.bonded[l] = pairs.bonded[k];
    const Vec3 d = p.pos[i] - p.pos[j], v = p.vel[i] - p.vel[j];
    in.dx[l] = d.x(), in.dy[l] = d.y(), in.dz[l] = d.z();
    in.vx[l] = v.x(), in.vy[l] = v.y(), in.vz[l] = v.z();
    if constexpr (Viscous) {
      const Vec3 a = law.acc_[i] - law.acc_[j];
      in.ax[l] = a.x(), in.ay[l] = a.y(), in.az[l] = a.z();
    }
    const Vec3 &wi = p.angvel[i], &wj = p.angvel[j];
    in.wix[l] = wi.x(), in.wiy[l] = wi.y(), in.wiz[l] = wi.z();
    in.wjx[l] = wj.x(), in.wjy[l] = wj.y(), in.wjz[l] = wj.z();
    const Quat &qi = p.orient[i], &qj = p.orient[j];
    in.qiw[l] = qi.w(), in.qix[l] = qi.x(), in.qiy[l] = qi.y(), in.qiz[l] = qi.z();
    in.qjw[l] = qj.w(), in.qjx[l] = qj.x(), in.qjy[l] = qj.y(), in.qjz[l] = qj.z();
    const ContactState& s = st[k];
    in.nix[l] = s.ni.x(), in.niy[l] = s.ni.y(), in.niz[l] = s.ni.z();
    in.njx[l] = s.nj.x(), in.njy[l] = s.nj.y(), in.njz[l] = s.nj.z();
    in.sx[l] = s.sx, in.phi[l] = s.phi, in.fvis[l] = s.fvis;
  }
}

// An ok lane's results into the contact's state and the pair's output (the pointers did not
// move).
template <bool Rolling, bool Sliding, bool Twisting>
void store_lane(const adhesive::BatchOut& b, int l, ContactState& s, PairOut& o) {
  if constexpr (Rolling) s.xi = Vec3(b.xix[l], b.xiy[l], b.xiz[l]);
  if constexpr (Sliding) s.zeta = Vec3(b.zx[l], b.zy[l], b.zz[l]);
  if constexpr (Twisting) s.phi = b.phi[l];
  s.sx = b.sx[l];
  s.f = Vec3(b.fx[l], b.fy[l], b.fz[l]);
  s.ti = Vec3(b.tix[l], b.tiy[l], b.tiz[l]);
  s.tj = Vec3(b.tjx[l], b.tjy[l], b.tjz[l]);
  s.fvis = b.fvis[l];
  o.f = Vec3(b.ftx[l], b.fty[l], b.ftz[l]);
  o.ti = s.ti;
  o.tj = s.tj;
}

template <bool Rolling, bool Sliding, bool Twisting, bool Viscous>
void kernel(AdhesiveFriction& law, Simulation& sim) {
  auto& p = sim.scene.particles;
  auto& pairs = sim.scene.pairs;
  auto& st = pairs.state<ContactState>(AdhesiveFriction::kKey);
  // Contacts found at the very first evaluation are initial bonds: no connection energy.
  const bool first_eval = !law.evaluated_;
  // Elapsed time since the last evaluation (0 for a repeated call at the same instant).
  const double dt = sim.scene.dt, h = 0.5 * dt;
  const double tau = law.begun_ && !first_eval ? dt : 0.0;
  const double tol = law.m_.tol;
  constexpr bool kRot = Rolling || Sliding || Twisting;
  const size_t m = pairs.size();
  law.out_.resize(m);
  const size_t nb = (m + kBlock - 1) / kBlock;
  law.dis_.assign(nb, {0.0, 0.0, 0.0, 0.0, 0.0});
  PairOut* const out = law.out_.data();
  const long lnb = long(nb);
  // Monodisperse scenes take the vectorised common path (batch.hpp) first.
  const bool batched = law.mono_ && law.vector_path_;
  const adhesive::BatchConst bc = batch_constants(law, tau, h);

#pragma omp parallel for schedule(dynamic, 1) if (m > kParallelPairs)
  for (long b = 0; b < lnb; ++b) {
  double dis_c = 0, dis_r = 0, dis_s = 0, dis_t = 0, dis_v = 0;
  PairConst scratch;  // polydisperse scenes: this pair's constants
  adhesive::BatchIn in;
  adhesive::BatchOut bo;
  // The general evaluation of pair k: every case (creation, breaking, yielding springs,
  // polydisperse constants).
  auto evaluate_pair = [&](size_t k) {
      const uint32_t i = pairs.first[k], j = pairs.second[k];
      const double ri = p.radius[i], rj = p.radius[j];
      const Vec3 d = p.pos[i] - p.pos[j];
      const double sum_r = ri + rj;
      PairOut& o = out[k];
      if (!pairs.bonded[k]) {
        // Clearly apart (the exact test below decides near touching): nothing to do.
        if (d.squaredNorm() > sum_r * sum_r * (1 + 1e-9)) {
          o.clear();
          return;
        }
      }
      const double dist = d.norm(), delta = sum_r - dist;
      ContactState& s = st[k];
      if (!pairs.bonded[k]) {
        if (delta < 0) {
          o.clear();
          return;
        }
      }
      // Single material: a monodisperse scene uses the constants computed at setup.
      const PairConst& c = law.mono_ ? law.mono_c_ : (scratch = law.m_.make(ri * rj / sum_r), scratch);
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
        dis_c += stored_energy<Rolling, Sliding, Twisting>(c, s) -
                 0.5 * tau * (s.f.dot(vrel) + s.ti.dot(p.angvel[i]) + s.tj.dot(p.angvel[j]));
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
        const Vec3 vend = vrel + h * (law.acc_[i] - law.acc_[j]);
        fvis = c.cv * x * c.c.a0 * (-n.dot(vend));
        const double rate_half = -n.dot(vrel);
        dis_v += 0.5 * (created ? (first_eval ? 0.0 : dt) : tau) * ((created ? 0.0 : s.fvis) + fvis) * rate_half;
      }
      Vec3 f = fjkr * n, ti = Vec3::Zero(), tj = Vec3::Zero();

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
        if (moved) {
          s.ni = rotate(p.orient[i].conjugate(), ni);
          s.nj = rotate(p.orient[j].conjugate(), nj);
        }
        // Torques: t_i = -n_i x (k_r R xi + k_s r_i zeta), t_j = -n_j x (k_r R xi - k_s r_j zeta),
        // one cross product per side.
        Vec3 wi = Vec3::Zero(), wj = Vec3::Zero();
        if constexpr (Rolling) {
          const Vec3 xi = moved ? Vec3(R * (ni + nj)) : xi_raw;
          // Slip work: mean spring force over the step times the slip (second order).
          if (moved) dis_r += 0.5 * c.kr * (s.xi + xi).dot(xi_raw - xi);
          wi = (c.kr * R) * xi;
          wj = wi;
          s.xi = xi;
        }
        if constexpr (Sliding) {
          // Unless a correction moved the pointers, the raw displacement is the final one.
          Vec3 zeta0 = zeta0_raw;
          const Vec3 zeta = moved ? sliding_disp(ni, nj, &zeta0) : zeta_raw;
          if (moved) dis_s += 0.5 * c.ks * (s.zeta + zeta).dot(zeta_raw - zeta);
          // Exact gradient of U_s = k_s |zeta|^2 / 2: conserves angular momentum.
          f -= (c.ks * (sum_r - zeta0.dot(n)) * inv_dist) * zeta;
          wi += (c.ks * ri) * zeta;
          wj -= (c.ks * rj) * zeta;
          s.zeta = zeta;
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
        dis_c += -stored_energy<Rolling, Sliding, Twisting>(c, s) -
                 0.5 * dt * (f.dot(vrel) + ti.dot(p.angvel[i]) + tj.dot(p.angvel[j]));
      }
      s.sx = sq;
      s.f = f;
      s.ti = ti;
      s.tj = tj;
      s.fvis = fvis;
      o.f = f + fvis * n;
      o.ti = ti;
      o.tj = tj;
  };
  const size_t k_begin = size_t(b) * kBlock, k_end = std::min(m, size_t(b + 1) * kBlock);
  if (!batched) {
    for (size_t k = k_begin; k < k_end; ++k) evaluate_pair(k);
  } else {
    for (size_t k0 = k_begin; k0 < k_end; k0 += adhesive::kBatch) {
      const int lanes = int(std::min(k_end - k0, size_t(adhesive::kBatch)));
      gather_batch<Viscous>(law, p, pairs, st, k0, lanes, in);
      dis_v += adhesive::evaluate_batch<Rolling, Sliding, Twisting, Viscous>(bc, in, bo, lanes);
      for (int l = 0; l < lanes; ++l) {
        if (bo.ok[l] == 0) {
          evaluate_pair(k0 + size_t(l));
          continue;
        }
        store_lane<Rolling, Sliding, Twisting>(bo, l, st[k0 + size_t(l)], out[k0 + size_t(l)]);
      }
    }
  }
  law.dis_[size_t(b)] = {dis_c, dis_r, dis_s, dis_t, dis_v};
  }

  // Gather per particle, pairs in ascending order (what a serial loop over pairs would add).
  {
    const auto& off = pairs.offsets();
    const auto& inc = pairs.incident();
    const uint32_t* first = pairs.first.data();
    const long n = long(p.size());
    if (m > 0 && off.size() != size_t(n) + 1)
      throw Error("pair index out of date (no collider before the law?)", AdhesiveFriction::kKey);
#pragma omp parallel for schedule(static) if (n > kParallelMin)
    for (long i = 0; i < (m > 0 ? n : 0); ++i) {
      const uint32_t q0 = off[size_t(i)], q1 = off[size_t(i) + 1];
      if (q0 == q1) continue;
      Vec3 f = p.force[i];
      Vec3 t = p.torque[i];
      for (uint32_t q = q0; q < q1; ++q) {
        const uint32_t k = inc[q];
        const PairOut& o = out[k];
        if (first[k] == uint32_t(i)) {
          f += o.f;
          if constexpr (kRot) t += o.ti;
        } else {
          f -= o.f;
          if constexpr (kRot) t += o.tj;
        }
      }
      p.force[i] = f;
      if constexpr (kRot) p.torque[i] = t;
    }
  }
  double dis_c = 0, dis_r = 0, dis_s = 0, dis_t = 0, dis_v = 0;
  for (const auto& x : law.dis_) dis_c += x[0], dis_r += x[1], dis_s += x[2], dis_t += x[3], dis_v += x[4];
  law.evaluated_ = true;
  law.begun_ = false;
  auto& e = sim.scene.energy;
  e.book(law.ch_dis_c_, dis_c);
  if constexpr (Rolling) e.book(law.ch_dis_r_, dis_r);
  if constexpr (Sliding) e.book(law.ch_dis_s_, dis_s);
  if constexpr (Twisting) e.book(law.ch_dis_t_, dis_t);
  if constexpr (Viscous) e.book(law.ch_dis_v_, dis_v);
}

const Registrar reg{EnginePlugin{
    "law.adhesive_friction", EngineKind::Law,
    "Adhesive elastic spheres with friction (Wada et al. 2007; Arakawa et al. 2022): JKR "
    "normal force with contact hysteresis (forms at touch, breaks at -delta_c), viscoelastic "
    "normal damping F = (2E*T_vis/nu^2) a d(delta)/dt, rolling/sliding/twisting springs that "
    "yield at xi_crit/zeta_crit/phi_crit. Single material; radii from the particles. Books "
    "stored.{normal,rolling,sliding,twisting} and dissipated.{connection,rolling,sliding,"
    "twisting,viscous}. See docs/physics.md.",
    {real("surface_energy", "J/m^2", 0.1, 1e-6, 10, "surface energy gamma (ice: 0.1)"),
     real("young", "Pa", 7e9, 1e6, 1e13, "Young's modulus E (ice: 7 GPa)"),
     real("poisson", "1", 0.25, 0.01, 0.49, "Poisson's ratio nu (ice: 0.25)"),
     real("t_vis", "s", 6e-12, 0, 1e-9,
          "viscoelastic time T_vis of the normal damping (ice: 6 ps; 0: no damping)"),
     real("xi_crit", "m", 0.8e-9, 1e-12, 1e-7, "critical rolling displacement xi_crit"),
     real("zeta_crit", "m", 0, 0, 1e-6,
          "critical sliding displacement; 0 = Wada value (2 - nu) a0 / (16 pi)"),
     real("phi_crit", "rad", 0, 0, 10, "critical twisting angle; 0 = Wada value 1/(16 pi)"),
     text("twisting_modulus", "half_shear",
          "shear modulus in k_t = (16/3) G_t a0^3: half_shear G/2, shear G, sliding_modulus G*",
          {"half_shear", "shear", "sliding_modulus"}),
     flag("friction", true, "master switch: false leaves normal (JKR) and viscous forces only"),
     flag("rolling", true, "rolling resistance (k_r = 4 F_c / R)"),
     flag("sliding", true, "sliding resistance (k_s = 8 a0 G*)"),
     flag("twisting", true, "twisting resistance (k_t = (16/3) G_t a0^3)"),
     flag("viscous", true, "viscoelastic normal damping (needs t_vis > 0)"),
     real("jkr_tolerance", "1", 1e-12, 1e-16, 1e-3,
          "relative tolerance of the Newton solve for the contact radius a(delta)"),
     flag("vector_path", true,
          "monodisperse scenes: evaluate the common case (bonded, no spring yielding) "
          "vectorised; false: every contact by the general scalar code (same result to "
          "round-off, slower)")},
    [](const Params& p) { return std::make_unique<AdhesiveFriction>(p); }}};

}  // namespace
}  // namespace agglo
