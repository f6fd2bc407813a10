// law.adhesive_friction: the contact model of Wada et al. (2007) as used by Arakawa et al.
// (2022, 2023): JKR adhesion with contact hysteresis, Krijt-type viscoelastic normal damping,
// and rolling, sliding and twisting springs with critical displacements (pointer corrections).
// Every joule is booked: stored.* per mechanism, dissipated.* per mechanism. docs/physics.md
// writes out the equations; ../shared/physics-reference.md has the numbers for ice.
//
// Per contact we keep the contact pointers in the two body frames, s = sqrt(a/a0) (the Newton
// warm start), the twisting angle and the viscous normal force; the last evaluation's springs
// and forces are rebuilt from these where they are needed (contact.hpp). The sub-model
// combination is a template instantiation chosen once at construction, so a switched-off
// mechanism costs nothing.
#include <algorithm>
#include <array>
#include <cmath>
#include <omp.h>
#include <cstring>
#include <string>
#include <limits>
#include <utility>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "core/part_balance.hpp"
#include "core/registry.hpp"
#include "core/simulation.hpp"
#include "plugins/laws/adhesive_friction/batch.hpp"
#include "plugins/laws/adhesive_friction/contact.hpp"
#include "plugins/laws/adhesive_friction/energy_sums.hpp"
#include "plugins/laws/adhesive_friction/jkr.hpp"
#include "plugins/laws/adhesive_friction/scalar_pair.hpp"

namespace agglo {
namespace {

using namespace adhesive;

// Pairs per block of a part's loop (its contacts are listed, evaluated in batches, then their
// forces added to the particles).
constexpr size_t kBlock = 512;
// The parts' ranges are cut at multiples of this many pairs (the units of PartBalance): the
// energies are summed exactly (energy_sums.hpp) and each pair's forces do not depend on its
// batch, so a cut can fall anywhere; this only bounds PartBalance's resolution.
constexpr size_t kCutUnit = 64;
// Below this many pairs a parallel loop costs more in thread wake-ups than it saves.
constexpr size_t kParallelPairs = 1024;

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
    remember_yield_ = p.flag("remember_yield");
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
    // The accelerations of the previous evaluation, for the end-of-step velocity estimate of
    // dδ/dt.
    if (viscous_) sim.keep_previous_forces();
    refresh_radii(sim.scene.particles);
  }

  void begin_step(Simulation&) override {
    begun_ = true;  // the integrator is about to move the particles by one step of dt
  }

  void step(Simulation& sim) override {
    if (sim.scene.particles.size() != n_seen_) refresh_radii(sim.scene.particles);
    kernel_(*this, sim);
  }

  void measure_energy(const Simulation& sim, EnergyLedger& e) const override {
    if (n_seen_ == size_t(-1)) return;  // not set up: no channels yet
    const auto& pairs = sim.scene.pairs;
    const auto& p = sim.scene.particles;
    auto& st = const_cast<PairList&>(pairs).state<ContactState>(kKey);
    // The state describes the last evaluation: its configuration is this one, unless a step
    // has begun since (then its drift and turn are undone).
    const double tau = begun_ && evaluated_ ? sim.scene.dt : 0.0;
    double un = 0, ur = 0, us = 0, ut = 0;
    for (size_t k = 0; k < pairs.size(); ++k) {
      if (!pairs.bonded[k]) continue;
      const ContactState& s = st[k];
      const uint32_t i = pairs.first[k], j = pairs.second[k];
      const PairConst c = consts(p.radius[i], p.radius[j]);
      un += c.c.energy(s.sx * s.sx);
      if (rolling_ || sliding_) {
        const Geometry g = last_geometry<true, true>(c, s, p, i, j, tau);
        if (rolling_) ur += 0.5 * c.kr * g.xi.squaredNorm();
        if (sliding_) us += 0.5 * c.ks * g.zeta.squaredNorm();
      }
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
  bool remember_yield_ = true;
  double mono_r_ = 0;
  PairConst mono_c_;
  // Parallel evaluations: each particle's owning part (kShared: its pairs lie in two parts),
  // the pairs [shared_lo_, shared_hi_) that hold every pair touching a shared particle, and
  // their outputs (out_[k - shared_lo_]); for the pair table of generation owner_generation_
  // cut at owner_cuts_.
  static constexpr int8_t kNoPair = -2, kShared = -1;
  std::vector<int8_t> owner_;
  size_t shared_lo_ = 0, shared_hi_ = 0;
  std::vector<PairOut> out_;
  uint64_t owner_generation_ = 0;
  size_t owner_n_ = 0;
  std::vector<size_t> owner_cuts_;
  // The parts' ranges of pair blocks, moved to equal times as the run goes.
  PartBalance balance_;
  std::vector<size_t> whole_;  // a serial evaluation's one range
  // Which part owns each particle when part p takes the pair blocks [cuts[p], cuts[p + 1]),
  // in those parts (the pair table's stretches each thread wrote in the collider's rebuild):
  // part p settles the particles from the first one of its pairs to the next part's. First it
  // marks the particles of its own pairs that lie there and lists those that lie elsewhere;
  // then it settles the ones the other parts listed in its range; then it finds, among its
  // pairs, those touching a shared particle (near a cut: a few slabs of cells' worth).
  void assign_owners(const PairList& pairs, size_t n, const std::vector<size_t>& cuts) {
    if (pairs.generation() == owner_generation_ && n == owner_n_ && cuts == owner_cuts_) return;
    owner_generation_ = pairs.generation(), owner_n_ = n, owner_cuts_ = cuts;
    const size_t m = pairs.size();
    const int parts = int(cuts.size()) - 1;
    const uint32_t *first = pairs.first.data(), *second = pairs.second.data();
    auto pair_at = [&](int part) { return std::min(m, cuts[size_t(part)] * kCutUnit); };
    auto particle_at = [&](int part) {
      return part == 0 ? size_t(0) : part == parts ? n : pair_at(part) < m ? size_t(first[pair_at(part)]) : n;
    };
    owner_.resize(n);
    elsewhere_.resize(size_t(parts));
    bool stale[ThreadTeam::kMaxThreads] = {};  // a part's pair naming a particle beyond n
    auto& team = ThreadTeam::instance();
    // (The loops' bounds and pointers are locals: a store of an int8_t may alias anything, and
    // through the captured references they would be loaded again after each one.)
    team.run(parts, [&](int part) {
      const size_t lo = particle_at(part), hi = particle_at(part + 1);
      const size_t k_end = pair_at(part + 1);
      int8_t* const owner = owner_.data();
      std::fill(owner + lo, owner + hi, kNoPair);
      auto& away = elsewhere_[size_t(part)];
      away.clear();
      bool beyond = false;
      for (size_t k = pair_at(part); k < k_end; ++k)
        for (const uint32_t x : {first[k], second[k]}) {
          if (x >= n) beyond = true;
          else if (x < lo || x >= hi) away.push_back(x);
          else owner[x] = int8_t(part);  // (only this part writes here: a store, no test)
        }
      stale[part] = beyond;
    });
    if (std::any_of(stale, stale + parts, [](bool s) { return s; }))
      throw Error("pair table out of date (no collider before the law?)", kKey);
    team.run(parts, [&](int part) {
      const size_t lo = particle_at(part), hi = particle_at(part + 1);
      int8_t* const owner = owner_.data();
      for (int other = 0; other < parts; ++other)
        for (const uint32_t x : elsewhere_[size_t(other)])
          if (x >= lo && x < hi) {
            int8_t& o = owner[x];
            o = o == kNoPair || o == int8_t(other) ? int8_t(other) : kShared;
          }
    });
    size_t window[ThreadTeam::kMaxThreads][2];
    team.run(parts, [&](int part) {
      const int8_t* const owner = owner_.data();
      size_t a = m, b = 0;
      for (size_t k = pair_at(part), k_end = pair_at(part + 1); k < k_end; ++k)
        if (owner[first[k]] == kShared || owner[second[k]] == kShared) a = std::min(a, k), b = k + 1;
      window[part][0] = a, window[part][1] = b;
    });
    shared_lo_ = m, shared_hi_ = 0;
    for (int part = 0; part < parts; ++part)
      shared_lo_ = std::min(shared_lo_, window[part][0]), shared_hi_ = std::max(shared_hi_, window[part][1]);
    if (shared_lo_ > shared_hi_) shared_lo_ = shared_hi_ = 0;
    out_.resize(shared_hi_ - shared_lo_);
  }
  std::vector<std::vector<uint32_t>> elsewhere_;  // assign_owners: each part's particles outside its range
  double per_joule_ = 0;  // energy quanta per joule (energy_sums.hpp), for the smallest pair
  // Elapsed time since the last evaluation is dt if begin_step() ran in between (a regular
  // step), 0 otherwise (the evaluation of the initial forces in Simulation::setup, a repeated
  // call, the warm-up evaluation after a restart).
  bool evaluated_ = false, begun_ = false;
  bool prefetch_ = false;  // this evaluation's gather prefetches (kPrefetchFrom)
  // Vector path with remember_yield: whether each pair's rolling or sliding spring yielded at
  // its last evaluation (for the pair table of generation yielded_generation_). Such a contact
  // mostly yields again, so it goes straight to the batches with corrections instead of being
  // evaluated twice. Only a route: the variant with corrections gives a contact that does not
  // yield the plain variant's bits (tests/performance/test_vector_path.cpp), so the marks may
  // be lost at any time (a new pair table, a restart) without changing a result.
  std::vector<uint8_t> yielded_;
  uint64_t yielded_generation_ = 0;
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
    per_joule_ = quanta_per_joule(mono_c_.c.energy_unit);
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
BatchConst batch_constants(const AdhesiveFriction& law, double tau, double h) {
  const PairConst& c = law.mono_c_;
  BatchConst b{};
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
  b.xi_crit = c.xi_crit, b.zeta_crit = c.zeta_crit;
  b.tau = tau;
  b.h = h;
  b.per_joule = law.per_joule_;
  return b;
}

// Lanes of a batch of the corrections variant: a block's yielding contacts are few (none in
// most blocks; 1-63 of its ~300-450 contacts in the others in the bench's collisions), and a
// 64-lane batch with four correction passes costs as much for one of them as for all.
constexpr int kCorrectionLanes = 16;

// The gather fetches the data of the pair kPrefetch ahead where each part (thread) has
// kPrefetchFrom particles or more: the second particles of a pair are scattered (the first
// ones come in order, which the hardware prefetcher follows), and beyond the caches each of
// them would be a wait. What counts is one thread's share: it is what must fit in the caches of
// the thread's core. Below, the ten prefetches a pair only cost. Interleaved A/B runs, time
// with prefetches over time without (docs/performance.md): 1 thread 1.037 at 2 x 12 500
// grains, 0.90-0.95 at 2 x 25 000; 2 threads 1.018 at 2 x 25 000, 0.96 at 2 x 37 500
// and 0.95 at 2 x 50 000.
constexpr int kPrefetch = 16;
constexpr size_t kPrefetchFrom = 32768;

// Lanes [0, lanes) of a batch of N from the bonded pairs idx[q0], idx[q0 + 1], ... (of nq).
template <bool Viscous, bool Corrections, int N>
void gather_batch(const AdhesiveFriction& law, const Particles& p, const PairList& pairs,
                  const BigVector<ContactState>& st, const uint32_t* idx, int q0, int nq,
                  int lanes, BatchIn& in) {
  const int prefetch_end = law.prefetch_ ? nq - kPrefetch : 0;
  for (int l = 0; l < lanes; ++l) {
    const int q = q0 + l;
    const size_t k = idx[q];
    const uint32_t i = pairs.first[k], j = pairs.second[k];
    if (q < prefetch_end) {
      const size_t kn = idx[q + kPrefetch];
      const uint32_t jn = pairs.second[kn];
      __builtin_prefetch(&p.pos[jn]);
      __builtin_prefetch(&p.vel[jn]);
      __builtin_prefetch(&p.angvel[jn]);
      __builtin_prefetch(&p.orient[jn]);
      if constexpr (Viscous) __builtin_prefetch(&p.prev_force[jn]), __builtin_prefetch(&p.mass[jn]);
      __builtin_prefetch(&p.force[jn], 1), __builtin_prefetch(&p.torque[jn], 1);
      // The contact states come in order, but at 72 B each they outrun the hardware prefetcher.
      const char* sn = reinterpret_cast<const char*>(&st[kn]);
      __builtin_prefetch(sn), __builtin_prefetch(sn + sizeof(ContactState) - 1);
    }
    in.bonded[l] = 1;
    const Vec3 d = p.pos[i] - p.pos[j], v = p.vel[i] - p.vel[j];
    in.dx[l] = d.x(), in.dy[l] = d.y(), in.dz[l] = d.z();
    in.vx[l] = v.x(), in.vy[l] = v.y(), in.vz[l] = v.z();
    if constexpr (Viscous) {
      const Vec3 a = p.prev_force[i] / p.mass[i] - p.prev_force[j] / p.mass[j];
      in.ax[l] = a.x(), in.ay[l] = a.y(), in.az[l] = a.z();
    }
    const Vec3 w = p.angvel[i] - p.angvel[j];
    in.wx[l] = w.x(), in.wy[l] = w.y(), in.wz[l] = w.z();
    const Quat &qi = p.orient[i], &qj = p.orient[j];
    in.qiw[l] = qi.w(), in.qix[l] = qi.x(), in.qiy[l] = qi.y(), in.qiz[l] = qi.z();
    in.qjw[l] = qj.w(), in.qjx[l] = qj.x(), in.qjy[l] = qj.y(), in.qjz[l] = qj.z();
    const ContactState& s = st[k];
    in.nix[l] = s.ni.x(), in.niy[l] = s.ni.y(), in.niz[l] = s.ni.z();
    in.njx[l] = s.nj.x(), in.njy[l] = s.nj.y(), in.njz[l] = s.nj.z();
    in.sx[l] = s.sx, in.phi[l] = s.phi, in.fvis[l] = s.fvis;
    if constexpr (Corrections) {
      const Vec3 &wi = p.angvel[i], &wj = p.angvel[j];
      in.wix[l] = wi.x(), in.wiy[l] = wi.y(), in.wiz[l] = wi.z();
      in.wjx[l] = wj.x(), in.wjy[l] = wj.y(), in.wjz[l] = wj.z();
    }
  }
  // Padding: lanes that are not bonded (never ok), with harmless finite values.
  if (lanes == N) return;
  double* const zero[] = {in.dy, in.dz, in.vx, in.vy, in.vz, in.ax, in.ay, in.az, in.wx, in.wy,
                          in.wz, in.qix, in.qiy, in.qiz, in.qjx, in.qjy, in.qjz, in.nix, in.niy,
                          in.niz, in.njx, in.njy, in.njz, in.phi, in.fvis, in.bonded};
  for (double* f : zero) std::fill(f + lanes, f + N, 0.0);
  for (double* f : {in.dx, in.qiw, in.qjw, in.sx}) std::fill(f + lanes, f + N, 1.0);
  if constexpr (Corrections)
    for (double* f : {in.wix, in.wiy, in.wiz, in.wjx, in.wjy, in.wjz}) std::fill(f + lanes, f + N, 0.0);
}

// An ok lane's results into the contact's state (and its pointers if a correction moved them)
// and the pair's output.
template <bool Rolling, bool Sliding, bool Twisting, bool Corrections>
[[gnu::always_inline]] inline void store_lane(const BatchOut& b, int l, ContactState& s, PairOut& o) {
  if (Corrections && b.moved[l] != 0) {
    s.ni = Vec3(b.nix[l], b.niy[l], b.niz[l]);
    s.nj = Vec3(b.njx[l], b.njy[l], b.njz[l]);
  }
  if constexpr (Twisting) s.phi = b.phi[l];
  s.sx = b.sx[l];
  s.fvis = b.fvis[l];
  o.f = Vec3(b.ftx[l], b.fty[l], b.ftz[l]);
  o.ti = Vec3(b.tix[l], b.tiy[l], b.tiz[l]);
  o.tj = Vec3(b.tjx[l], b.tjy[l], b.tjz[l]);
}

// The batches of the bonded pairs list[0 .. count): vectorised, each lane that is not ok by
// the scalar code, except (plain variant) the slipping ones, which are listed in `slipping`
// for the variant with corrections. Returns how many were listed. out[k - k0]: pair k's output.
// The variant with corrections marks in yielded[k] (if given) whether pair k's pointers moved.
template <bool Rolling, bool Sliding, bool Twisting, bool Viscous, bool Corrections>
int run_batches(const AdhesiveFriction& law, const PairLoop& ctx, const BatchConst& bc,
                const uint32_t* list, int count, BatchIn& in, BatchOut& bo, ExactSums& sums,
                PairConst& scratch, PairOut* out, size_t k0, uint32_t* slipping, uint8_t* yielded) {
  auto& st = ctx.st;
  int ns = 0;
  constexpr int N = Corrections ? kCorrectionLanes : kBatch;
  for (int q0 = 0; q0 < count; q0 += N) {
    const int lanes = std::min(count - q0, N);
    gather_batch<Viscous, Corrections, N>(law, ctx.p, ctx.pairs, st, list, q0, count, lanes, in);
    sums.add(evaluate_batch<Rolling, Sliding, Twisting, Viscous, Corrections, N>(bc, in, bo));
    for (int l = 0; l < lanes; ++l) {
      const size_t k = list[size_t(q0 + l)];
      if (Corrections && yielded) yielded[k] = bo.ok[l] != 0 && bo.moved[l] != 0;
      if (bo.ok[l] != 0) store_lane<Rolling, Sliding, Twisting, Corrections>(bo, l, st[k], out[k - k0]);
      else if (!Corrections && bo.slip[l] != 0) slipping[ns++] = uint32_t(k);
      else evaluate_pair<Rolling, Sliding, Twisting, Viscous>(ctx, k, sums, scratch, out[k - k0]);
    }
  }
  return ns;
}

// Pairs [k_begin, k_end)'s outputs o[k - k_begin] onto the particles that `part` owns (all of
// them without owners, a serial evaluation), in ascending pair order; a pair touching a
// shared particle also leaves its output in shared_out[k - shared_lo] for the gather. (A
// function of plain pointers: Eigen's vector stores may alias anything, and through the
// loop's captured references every pointer would be loaded again after each store.)
template <bool Torques>
void add_block_forces(size_t k_begin, size_t k_end, int part, const int8_t* owner,
                      const uint8_t* bonded, const uint32_t* first, const uint32_t* second,
                      const PairOut* o, Vec3* force, Vec3* torque, PairOut* shared_out,
                      size_t shared_lo) {
  for (size_t k = k_begin; k < k_end; ++k) {
    if (!bonded[k]) continue;
    const uint32_t i = first[k], j = second[k];
    const PairOut& ok = o[k - k_begin];
    const bool own_i = !owner || owner[i] == part, own_j = !owner || owner[j] == part;
    if (own_i) {
      force[i] += ok.f;
      if constexpr (Torques) torque[i] += ok.ti;
    }
    if (own_j) {
      force[j] -= ok.f;
      if constexpr (Torques) torque[j] += ok.tj;
    }
    if (!(own_i && own_j)) shared_out[k - shared_lo] = ok;
  }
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
  const size_t units = (m + kCutUnit - 1) / kCutUnit;
  // Monodisperse scenes take the vectorised common path (batch.hpp) first.
  const bool batched = law.mono_ && law.vector_path_;
  const BatchConst bc = batch_constants(law, tau, h);
  const PairLoop ctx{p, pairs, st, law.mono_ ? &law.mono_c_ : nullptr, law.mono_r_, &law.m_,
                     dt, h, tau, tol, law.per_joule_, first_eval};

  // The pairs are split into `parts` consecutive ranges (one per thread). A particle whose
  // pairs all lie in one part is that part's own: it adds their forces as it goes, in
  // ascending pair order. The few particles near a boundary between parts (shared) gather
  // theirs afterwards from the pairs' outputs, in the same ascending order. So the forces are
  // those of a serial loop, and the energies are exact sums (energy_sums.hpp), whatever the
  // number of threads and wherever the ranges are cut (they follow the parts' measured times:
  // core/part_balance.hpp).
  const bool parallel = worth_threads(long(m), long(kParallelPairs));
  const int parts = parallel ? std::min(ThreadTeam::threads(), 64) : 1;  // (owner_ is int8_t)
  law.whole_.assign({0, units});
  const std::vector<size_t>& cuts = parallel ? law.balance_.cuts(units, parts) : law.whole_;
  auto pair_at = [&](int part) { return std::min(m, cuts[size_t(part)] * kCutUnit); };
  ExactSums part_sums[ThreadTeam::kMaxThreads];
  if (parallel) law.assign_owners(pairs, p.size(), cuts);
  law.prefetch_ = p.size() / size_t(parts) >= kPrefetchFrom;
  const uint8_t* const bonded = pairs.bonded.data();
  const uint32_t* const first = pairs.first.data();
  const uint32_t* const second = pairs.second.data();
  const int8_t* const owner = law.owner_.data();
  const Vec3* const pos = p.pos.data();
  const double apart2 = 4 * law.mono_r_ * law.mono_r_ * (1 + 1e-9);  // (batched: monodisperse)
  const bool remember = batched && law.remember_yield_;
  if (remember && (law.yielded_generation_ != pairs.generation() || law.yielded_.size() != m)) {
    if (law.yielded_.capacity() < m) law.yielded_.reserve(m + m / 8);  // (no allocation a step)
    law.yielded_.assign(m, 0);
    law.yielded_generation_ = pairs.generation();
  }
  uint8_t* const yielded = remember ? law.yielded_.data() : nullptr;

  auto run_part = [&](int part) {
    const double started = parallel ? omp_get_wtime() : 0.0;
    ExactSums sums;
    const size_t part_end = pair_at(part + 1);
    for (size_t k_begin = pair_at(part); k_begin < part_end; k_begin += kBlock) {
      PairConst scratch;  // polydisperse scenes: this pair's constants
      BatchIn in;
      BatchOut bo;
      std::array<PairOut, kBlock> o;  // o[k - k_begin] for pair k
      const size_t k_end = std::min(part_end, k_begin + kBlock);
      if (!batched) {
        for (size_t k = k_begin; k < k_end; ++k)
          evaluate_pair<Rolling, Sliding, Twisting, Viscous>(ctx, k, sums, scratch, o[k - k_begin]);
      } else {
        // Pairs not in contact: a distance test, and the scalar code for the few that touch.
        // The bonded ones are listed for the vector path, so that its lanes are all contacts:
        // those that yielded last time straight for the batches with corrections.
        std::array<uint32_t, kBlock> idx, slipping, near;
        // A pair clearly apart (evaluate_pair's own first test) is passed over here: its
        // output is never read, since only bonded pairs add forces. The listing loop calls
        // nothing, so that its counts stay in registers (with a call in it, they went through
        // memory at every pair); the pairs near enough to touch are evaluated after it (and,
        // as before, a pair at a NaN distance).
        size_t nq = 0, ny = 0, nn = 0;
        for (size_t k = k_begin; k < k_end; ++k) {
          if (bonded[k]) (yielded && yielded[k] ? slipping[ny++] : idx[nq++]) = uint32_t(k);
          else if (!((pos[first[k]] - pos[second[k]]).squaredNorm() > apart2)) near[nn++] = uint32_t(k);
        }
        for (size_t t = 0; t < nn; ++t)
          evaluate_pair<Rolling, Sliding, Twisting, Viscous>(ctx, near[t], sums, scratch, o[near[t] - k_begin]);
        // The contacts, then those whose rolling or sliding spring yields (or yielded last
        // time), with the pointer corrections (batches of slipping contacts only: the
        // corrections cost each lane four passes).
        const int ns = run_batches<Rolling, Sliding, Twisting, Viscous, false>(
            law, ctx, bc, idx.data(), int(nq), in, bo, sums, scratch, o.data(), k_begin, slipping.data() + ny,
            nullptr);
        run_batches<Rolling, Sliding, Twisting, Viscous, true>(law, ctx, bc, slipping.data(), int(ny) + ns, in,
                                                               bo, sums, scratch, o.data(), k_begin, nullptr,
                                                               yielded);
      }
      // The block's forces onto its own particles; pairs not in contact contribute nothing.
      add_block_forces<kRot>(k_begin, k_end, part, parallel ? owner : nullptr, bonded, first,
                             second, o.data(), p.force.data(), p.torque.data(), law.out_.data(),
                             law.shared_lo_);
    }
    part_sums[part] = sums;
    if (parallel) law.balance_.record(part, omp_get_wtime() - started);
  };
  // The particle loops follow the parts (Scene::particle_cuts): each first particle of a
  // part's pairs is the part's (pairs come ordered by first particle).
  auto& split = sim.scene.particle_cuts;
  split.clear();
  if (parallel) {
    split.assign(size_t(parts) + 1, long(p.size()));
    split[0] = 0;
    for (int q = 1; q < parts; ++q)
      if (pair_at(q) < m) split[size_t(q)] = long(first[pair_at(q)]);
    ThreadTeam::instance().run(parts, run_part);
    law.balance_.rebalance();
  } else {
    run_part(0);
  }

  if (parallel) {
    // The shared particles add their pairs' outputs in ascending pair order (as a serial loop
    // would: their forces hold no contribution of this law yet).
    constexpr int8_t kShared = AdhesiveFriction::kShared;
    for (size_t k = law.shared_lo_; k < law.shared_hi_; ++k) {
      if (!bonded[k]) continue;
      const uint32_t i = first[k], j = second[k];
      if (owner[i] != kShared && owner[j] != kShared) continue;
      const PairOut& ok = law.out_[k - law.shared_lo_];
      if (owner[i] == kShared) {
        p.force[i] += ok.f;
        if constexpr (kRot) p.torque[i] += ok.ti;
      }
      if (owner[j] == kShared) {
        p.force[j] -= ok.f;
        if constexpr (kRot) p.torque[j] += ok.tj;
      }
    }
  }
  ExactSums all;
  for (int q = 0; q < parts; ++q) all.add(part_sums[q]);
  law.evaluated_ = true;
  law.begun_ = false;
  auto& e = sim.scene.energy;
  auto joules = [&](__int128 q) { return ExactSums::joules(q, law.per_joule_); };
  e.book(law.ch_dis_c_, joules(all.connection));
  if constexpr (Rolling) e.book(law.ch_dis_r_, joules(all.rolling));
  if constexpr (Sliding) e.book(law.ch_dis_s_, joules(all.sliding));
  if constexpr (Twisting) e.book(law.ch_dis_t_, joules(all.twisting));
  if constexpr (Viscous) e.book(law.ch_dis_v_, joules(all.viscous));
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
          "monodisperse scenes: evaluate bonded contacts vectorised (those whose rolling or "
          "sliding spring yields in a second vector pass with the pointer corrections); "
          "false: every contact by the general scalar code (same result to round-off, slower)"),
     flag("remember_yield", true,
          "vector path: a contact whose rolling or sliding spring yielded at its last evaluation "
          "goes straight to the pass with the pointer corrections (most yield again: one "
          "evaluation instead of two); false: every contact first through the plain pass. The "
          "same bits either way")},
    [](const Params& p) { return std::make_unique<AdhesiveFriction>(p); }}};

}  // namespace
}  // namespace agglo
