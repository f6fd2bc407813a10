// The JKR solve of the vectorised contact path (plugins/laws/adhesive_friction/batch.hpp,
// evaluate_batch): each lane must get the scalar solve's contact radius
// (jkr::Contact::solve_s_warm) from its warm start, whether it converges in two Newton steps
// or needs four, and a lane's result must not depend on what the other lanes of its batch need
// (a batch in which some lane needs more than two steps runs a second loop; the others must
// come out with the same bits as in a batch that does not).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>

#include "plugins/laws/adhesive_friction/batch.hpp"
#include "plugins/laws/adhesive_friction/jkr.hpp"

using namespace agglo;
using namespace agglo::adhesive;

namespace {

constexpr double kRadius = 1e-7;  // ice grains (physics-reference.md)
constexpr double kTol = 1e-12;    // the law's default jkr_tolerance

jkr::Contact ice_pair() {
  const double young = 7e9, poisson = 0.25, gamma = 0.1;
  return jkr::Contact(0.5 * kRadius, young / (2 * (1 - poisson * poisson)), gamma);
}

// The normal force only (every spring and the damping switched off): what is left is the solve.
BatchConst constants(const jkr::Contact& c) {
  BatchConst b{};
  b.r = kRadius, b.sum_r = 2 * kRadius, b.R = c.R;
  b.delta0 = c.delta0, b.delta_c = c.delta_c, b.Fc = c.Fc, b.a0 = c.a0;
  b.s_min = jkr::kSBreak, b.rhs_min = jkr::kRhsBreak, b.tol = kTol;
  b.per_joule = 1;
  return b;
}

// Lane l: a bonded contact at overlap delta along x, warm-started from s0.
void set_lane(BatchIn& in, int l, double delta, double s0) {
  in.dx[l] = 2 * kRadius - delta, in.dy[l] = 0, in.dz[l] = 0;
  in.qiw[l] = in.qjw[l] = 1;
  in.sx[l] = s0;
  in.bonded[l] = 1;
}

BatchOut evaluate(const BatchConst& c, const BatchIn& in) {
  BatchOut out{};
  evaluate_batch<false, false, false, false, false, kBatch>(c, in, out);
  return out;
}

}  // namespace

TEST_CASE("the vector path's JKR solve gives each lane the scalar solve's contact radius",
          "[performance][vector]") {
  const jkr::Contact pair = ice_pair();
  const BatchConst c = constants(pair);
  BatchIn in{};
  double delta[kBatch], s0[kBatch];
  int steps[kBatch];
  for (int l = 0; l < kBatch; ++l) {
    // Overlaps from near breaking (-0.9 delta_c) to twice the equilibrium overlap.
    delta[l] = -0.9 * pair.delta_c + (0.9 * pair.delta_c + 2 * pair.delta0) * l / (kBatch - 1);
    // Most lanes rest (their last overlap differs by 1e-4 delta0); every fourth moved by
    // 1-8 % of delta0 in one step, as at a hit.
    const double jump = l % 4 == 0 ? 0.01 * (1 + l % 8) : 1e-4;
    s0[l] = pair.solve_s_warm(delta[l] + jump * pair.delta0, 1.0, kTol);
    set_lane(in, l, delta[l], s0[l]);
    pair.solve_s_warm(delta[l], s0[l], kTol, &steps[l]);
  }
  const BatchOut out = evaluate(c, in);
  int ok_after_more = 0;
  for (int l = 0; l < kBatch; ++l) {
    INFO("lane " << l << ", delta / delta0 = " << delta[l] / pair.delta0 << ", scalar steps " << steps[l]);
    // Two steps or fewer: always the vector path's. More: its own if it converges within
    // four from the warm start, else left to the scalar code (not ok).
    if (steps[l] <= 2) CHECK(out.ok[l] == 1.0);
    if (out.ok[l] == 0) continue;
    ok_after_more += steps[l] > 2;
    const double s = pair.solve_s_warm(delta[l], s0[l], kTol);
    CHECK(std::abs(out.sx[l] - s) <= 1e-13 * s);
    // The force is JKR's at that radius: 4 F_c (x^3 - x^{3/2}), x = s^2.
    CHECK(std::abs(out.ftx[l] - pair.force(s * s, s)) <= 1e-12 * pair.Fc);
  }
  CHECK(ok_after_more > 0);  // the batch's second loop delivered some lanes
}

TEST_CASE("a lane's solve does not depend on what the other lanes of its batch need",
          "[performance][vector]") {
  const jkr::Contact pair = ice_pair();
  const BatchConst c = constants(pair);
  // Resting contacts only (two steps each), then the same with lane 5 hit hard (four steps).
  BatchIn calm{};
  for (int l = 0; l < kBatch; ++l) {
    const double delta = pair.delta0 * (0.2 + 0.01 * l);
    set_lane(calm, l, delta, pair.solve_s_warm(delta + 1e-4 * pair.delta0, 1.0, kTol));
  }
  BatchIn mixed = calm;
  mixed.sx[5] = pair.solve_s_warm(0.25 * pair.delta0 + 0.05 * pair.delta0, 1.0, kTol);
  int iterations = 0;
  pair.solve_s_warm(0.25 * pair.delta0, mixed.sx[5], kTol, &iterations);
  REQUIRE(iterations > 2);
  const BatchOut a = evaluate(c, calm), b = evaluate(c, mixed);
  REQUIRE(b.ok[5] == 1.0);
  for (int l = 0; l < kBatch; ++l) {
    if (l == 5) continue;
    INFO("lane " << l);
    CHECK(std::memcmp(&a.sx[l], &b.sx[l], sizeof(double)) == 0);
    CHECK(std::memcmp(&a.ftx[l], &b.ftx[l], sizeof(double)) == 0);
  }
}
