// Ballistic aggregation builders: build.bpca (particle-cluster) and build.bcca
// (cluster-cluster). See aggregation.hpp and docs/aggregates.md.
#include "plugins/builders/aggregation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "core/error.hpp"
#include "core/particles.hpp"
#include "core/registry.hpp"
#include "plugins/builders/sphere_grid.hpp"

namespace agglo {

double uniform01(std::mt19937_64& rng) { return double(rng() >> 11) * 0x1.0p-53; }

Vec3 random_direction(std::mt19937_64& rng) {
  const double z = 2 * uniform01(rng) - 1, phi = 2 * M_PI * uniform01(rng);
  const double s = std::sqrt(std::max(0.0, 1 - z * z));
  return {s * std::cos(phi), s * std::sin(phi), z};
}

Quat random_rotation(std::mt19937_64& rng) {
  const double u1 = uniform01(rng), u2 = uniform01(rng), u3 = uniform01(rng);
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  Quat q(b * std::cos(2 * M_PI * u3), a * std::sin(2 * M_PI * u2), a * std::cos(2 * M_PI * u2),
         b * std::sin(2 * M_PI * u3));  // (w, x, y, z)
  q.normalize();
  return q;
}

void perpendicular_basis(const Vec3& d, Vec3& u, Vec3& w) {
  const Vec3 a = std::fabs(d.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  u = a.cross(d).normalized();
  w = d.cross(u);
}

double sweep_contact(std::span<const Vec3> pa, std::span<const double> ra, std::span<const Vec3> pb,
                     std::span<const double> rb, const Vec3& d,
                     double t_max, double overlap, uint32_t& ia, uint32_t& ib) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  if (pa.empty() || pb.empty()) return inf;
  double ra_max = 0, rb_max = 0;
  for (double r : ra) ra_max = std::max(ra_max, r);
  for (double r : rb) rb_max = std::max(rb_max, r);
  const double reg_pad = rb_max;
  SphereGrid grid(2 * (ra_max + reg_pad));
  Vec3 ca = Vec3::Zero();
  for (const auto& x : pa) ca += x;
  ca /= double(pa.size());
  double bound = 0;  // every hit ball lies within `bound` of ca
  for (size_t j = 0; j < pa.size(); ++j) {
    grid.insert(uint32_t(j), pa[j], ra[j] + reg_pad);
    bound = std::max(bound, (pa[j] - ca).norm() + ra[j] + reg_pad);
  }
  double best = inf;
  for (size_t i = 0; i < pb.size(); ++i) {
    // Skip lines that pass outside A's bounding ball.
    const Vec3 v = ca - pb[i];
    const double tc = v.dot(d);
    if (v.squaredNorm() - tc * tc > bound * bound) continue;
    const double t1 = std::min(t_max, best);
    const double t0 = std::max(0.0, tc - bound);
    if (t0 > t1) continue;
    uint32_t j = 0;
    const double r_i = rb[i];
    const double t = grid.first_hit(
        pb[i], d, t0, t1, [&](uint32_t k) -> const Vec3& { return pa[k]; },
        [&](uint32_t k) { return ra[k] + r_i - overlap; }, j);
    if (t < best) best = t, ia = j, ib = uint32_t(i);
  }
  return best;
}

namespace {

void check_options(const AggregationOptions& o, const char* who) {
  if (o.n < 1) throw Error("n must be at least 1", who);
  if (!(o.radius > 0)) throw Error("radius must be positive", who);
  if (!(o.overlap >= 0 && o.overlap < o.radius))
    throw Error("overlap must be in [0, radius)", who);
  if (!(o.clearance >= 0)) throw Error("clearance must be >= 0", who);
}

ParticlesPtr to_particles(std::vector<Vec3> pos, const AggregationOptions& o) {
  Vec3 com = Vec3::Zero();
  for (const auto& x : pos) com += x;
  com /= double(pos.size());
  auto p = std::make_shared<Particles>();
  p->reserve(pos.size());
  for (const auto& x : pos) p->add_sphere(x - com, o.radius, o.density, 0);
  return p;
}

}  // namespace

ParticlesPtr build_bpca(const AggregationOptions& o, AggregationReport* report) {
  check_options(o, "build.bpca");
  AggregationReport rep;
  std::mt19937_64 rng(o.seed);
  const double r = o.radius;
  const double hit_r = 2 * r - o.overlap;     // centre distance of a new contact
  const double near_r = 2 * r + o.clearance;  // closer than this to a second grain: redraw
  const double reg_r = std::max(hit_r, near_r);
  SphereGrid grid(2 * reg_r);
  std::vector<Vec3> pos;
  pos.reserve(o.n);
  pos.push_back(Vec3::Zero());
  grid.insert(0, pos[0], reg_r);
  Vec3 sum = Vec3::Zero();
  double rmax = 0;  // upper bound of max_i |x_i - com| (exact after each recomputation)
  auto centre = [&](uint32_t k) -> const Vec3& { return pos[k]; };
  auto radius = [&](uint32_t) { return hit_r; };
  while (pos.size() < o.n) {
    const Vec3 com = sum / double(pos.size());
    const double disk = rmax + 2 * r;
    const Vec3 d = random_direction(rng);
    Vec3 u, w;
    perpendicular_basis(d, u, w);
    const double rho = disk * std::sqrt(uniform01(rng)), phi = 2 * M_PI * uniform01(rng);
    const Vec3 origin = com + rho * (std::cos(phi) * u + std::sin(phi) * w);
    ++rep.lines;
    const double reach = disk + 2 * reg_r;
    uint32_t j = 0;
    const double t = grid.first_hit(origin, d, -reach, reach, centre, radius, j);
    if (!std::isfinite(t)) {
      ++rep.misses;
      continue;
    }
    // Re-project onto the contact distance so it is exact to rounding.
    const Vec3 x = pos[j] + hit_r * (origin + t * d - pos[j]).normalized();
    bool clear = true;
    if (const auto* cell = grid.near(x))
      for (uint32_t k : *cell)
        if (k != j && (pos[k] - x).squaredNorm() < near_r * near_r) {
          clear = false;
          break;
        }
    if (!clear) {
      ++rep.rejected;
      continue;
    }
    const uint32_t id = uint32_t(pos.size());
    pos.push_back(x);
    grid.insert(id, x, reg_r);
    const Vec3 old_com = com;
    sum += x;
    const Vec3 new_com = sum / double(pos.size());
    rmax = std::max(rmax + (new_com - old_com).norm(), (x - new_com).norm());
    if ((pos.size() & 255) == 0) {  // tighten the bound now and then
      rmax = 0;
      for (const auto& y : pos) rmax = std::max(rmax, (y - new_com).norm());
    }
  }
  if (report) *report = rep;
  return to_particles(std::move(pos), o);
}

ParticlesPtr build_bcca(const AggregationOptions& o, AggregationReport* report) {
  check_options(o, "build.bcca");
  if ((o.n & (o.n - 1)) != 0)
    throw Error("n = " + std::to_string(o.n) + " is not a power of two", "build.bcca",
                "use n = 2^k, e.g. " + std::to_string(size_t(1) << size_t(std::log2(double(o.n)))));
  AggregationReport rep;
  std::mt19937_64 rng(o.seed);
  const double r = o.radius;
  const double near_r = 2 * r + o.clearance;
  std::vector<std::vector<Vec3>> clusters(o.n, std::vector<Vec3>{Vec3::Zero()});
  auto centred = [](std::vector<Vec3>& c) {
    Vec3 com = Vec3::Zero();
    for (const auto& x : c) com += x;
    com /= double(c.size());
    double rm = 0;
    for (auto& x : c) x -= com, rm = std::max(rm, x.norm());
    return rm;
  };
  while (clusters.size() > 1) {
    std::vector<std::vector<Vec3>> next;
    next.reserve(clusters.size() / 2);
    for (size_t k = 0; k + 1 < clusters.size(); k += 2) {
      std::vector<Vec3>& a = clusters[k];
      const double ra_max = centred(a);
      const std::vector<double> rad_a(a.size(), r);
      // Grid of A for the clearance check after a hit.
      SphereGrid grid(2 * near_r);
      for (size_t j = 0; j < a.size(); ++j) grid.insert(uint32_t(j), a[j], near_r);
      std::vector<Vec3> b0 = clusters[k + 1];
      const double rb_max = centred(b0);
      const std::vector<double> rad_b(b0.size(), r);
      std::vector<Vec3> b(b0.size());
      for (;;) {
        ++rep.lines;
        const Quat q = random_rotation(rng);
        const Vec3 d = random_direction(rng);
        Vec3 u, w;
        perpendicular_basis(d, u, w);
        const double disk = ra_max + rb_max + 2 * r;
        const double rho = disk * std::sqrt(uniform01(rng)), phi = 2 * M_PI * uniform01(rng);
        const double back = disk + 4 * r;  // B starts clear of A
        const Vec3 start = rho * (std::cos(phi) * u + std::sin(phi) * w) - back * d;
        for (size_t i = 0; i < b0.size(); ++i) b[i] = start + q * b0[i];
        uint32_t ia = 0, ib = 0;
        const double t = sweep_contact(a, rad_a, b, rad_b, d, 2 * back, o.overlap, ia, ib);
        if (!std::isfinite(t)) {
          ++rep.misses;
          continue;
        }
        for (auto& x : b) x += t * d;
        // Exact contact distance for the touching pair: shift B along the pair's normal.
        const Vec3 nrm = b[ib] - a[ia];
        const Vec3 shift = (2 * r - o.overlap) * nrm.normalized() - nrm;
        for (auto& x : b) x += shift;
        bool clear = true;
        for (size_t i = 0; i < b.size() && clear; ++i)
          if (const auto* cell = grid.near(b[i]))
            for (uint32_t j : *cell)
              if (!(i == ib && j == ia) && (a[j] - b[i]).squaredNorm() < near_r * near_r) {
                clear = false;
                break;
              }
        if (!clear) {
          ++rep.rejected;
          continue;
        }
        break;
      }
      a.insert(a.end(), b.begin(), b.end());
      next.push_back(std::move(a));
    }
    clusters.swap(next);
  }
  if (report) *report = rep;
  return to_particles(std::move(clusters[0]), o);
}

namespace {

ParamSpecs builder_specs(double n_def) {
  return {integer("n", n_def, 1, 1e8, "number of grains"),
          real("radius", "m", 1e-7, 1e-12, 1, "grain radius"),
          real("density", "kg/m^3", 1000, 1e-6, 1e6, "grain material density"),
          integer("seed", 1, 0, 9007199254740992.0, "seed of the std::mt19937_64 random stream"),
          real("overlap", "m", 0, 0, 1,
               "a new contact is placed at centre distance r_i + r_j - overlap (e.g. the JKR "
               "equilibrium overlap, 1.0203e-9 m for 0.1 um ice); must be < radius"),
          real("clearance", "m", 1e-10, 0, 1,
               "minimum surface gap to every grain other than the one hit; a first touch closer "
               "to a second grain is redrawn, so each grain makes exactly one contact")};
}

AggregationOptions options(const Params& p) {
  AggregationOptions o;
  o.n = size_t(p.integer("n"));
  o.radius = p.real("radius");
  o.density = p.real("density");
  o.seed = uint64_t(p.integer("seed"));
  o.overlap = p.real("overlap");
  o.clearance = p.real("clearance");
  return o;
}

const Registrar reg_bpca{FunctionPlugin{
    "build.bpca",
    "Ballistic particle-cluster aggregate (BPCA): each new grain comes along a uniformly random "
    "direction on a straight line whose offset is uniform over a disk of radius (an upper bound "
    "of the max centre distance from the centre of mass, + 2 radius) and sticks at its first "
    "touch (exact ray-sphere test on a sparse grid). Seeded and bit-reproducible. Returns "
    "particles in group 0 centred on their centre of mass; N - 1 contacts, no other pair "
    "closer than 2 radius + clearance.",
    builder_specs(1000), false,
    [](const Params& p, Simulation*) -> FunctionResult { return build_bpca(options(p)); }}};

const Registrar reg_bcca{FunctionPlugin{
    "build.bcca",
    "Ballistic cluster-cluster aggregate (BCCA): n = 2^k; at each level equal clusters are "
    "paired, the second given a uniform random rotation and shot at the first along a random "
    "direction with an offset uniform over a disk of radius R_a + R_b + 2 radius; hit-and-stick "
    "(same contact placement and clearance rule as build.bpca). Returns group 0 centred on "
    "the centre of mass.",
    builder_specs(1024), false,
    [](const Params& p, Simulation*) -> FunctionResult { return build_bcca(options(p)); }}};

}  // namespace
}  // namespace agglo
