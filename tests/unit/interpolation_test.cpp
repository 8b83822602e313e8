// Every interpolation kind against values worked out by hand from the definitions in
// core/include/mien/animation/interpolation.hpp, on uniform and non-uniform keys.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "mien/animation/interpolation.hpp"

namespace mien {
namespace {

double at(const std::vector<Key>& keys, Interpolation kind, double frame, double tension = kDefaultTension,
          double tolerance = 1e-9) {
  return TrackCurve{keys, kind, tension, tolerance}.sample(frame);
}

const std::vector<Key> kUniform = {{0, 0}, {10, 10}, {20, 4}};
const std::vector<Key> kNonUniform = {{0, 0}, {4, 8}, {20, 0}};
constexpr Interpolation kAll[] = {Interpolation::step,     Interpolation::linear,        Interpolation::bspline,
                                  Interpolation::cardinal, Interpolation::cardinal_hold, Interpolation::monotone};

TEST(Interpolation, NamesRoundTrip) {
  for (Interpolation kind : kAll) EXPECT_EQ(parse_interpolation(interpolation_name(kind)), kind);
  EXPECT_EQ(interpolation_name(Interpolation::cardinal_hold), "cardinal-hold");
  EXPECT_EQ(parse_interpolation("spline"), std::nullopt);
}

TEST(Interpolation, OneKeyIsConstantAndTheEndsHold) {
  const std::vector<Key> one = {{5, 3}};
  for (Interpolation kind : kAll) {
    EXPECT_EQ(at(one, kind, -100), 3);
    EXPECT_EQ(at(one, kind, 100), 3);
    EXPECT_EQ(at(kUniform, kind, -1), 0) << interpolation_name(kind);
    EXPECT_EQ(at(kUniform, kind, 25), 4) << interpolation_name(kind);
    EXPECT_DOUBLE_EQ(at(kUniform, kind, 0), 0) << interpolation_name(kind);
    EXPECT_DOUBLE_EQ(at(kUniform, kind, 20), 4) << interpolation_name(kind);
  }
}

TEST(Interpolation, StepAndLinear) {
  EXPECT_EQ(at(kUniform, Interpolation::step, 15), 10);
  EXPECT_EQ(at(kUniform, Interpolation::step, 9.999), 0);
  EXPECT_DOUBLE_EQ(at(kUniform, Interpolation::linear, 5), 5);
  EXPECT_DOUBLE_EQ(at(kUniform, Interpolation::linear, 15), 7);
  EXPECT_DOUBLE_EQ(at(kNonUniform, Interpolation::linear, 12), 4);
}

TEST(Interpolation, BSplineUsesPhantomEndPointsAndApproximatesInteriorKeys) {
  // p_{-1} = 2·0 − 10 = −10, p_3 = 2·4 − 10 = −2. At F = ½ the weights are 1/48, 23/48, 23/48, 1/48.
  EXPECT_NEAR(at(kUniform, Interpolation::bspline, 5), (-10 + 23 * 0 + 23 * 10 + 4) / 48.0, 1e-12);
  // At an interior key: (p_0 + 4 p_1 + p_2) / 6.
  EXPECT_NEAR(at(kUniform, Interpolation::bspline, 10), 44.0 / 6.0, 1e-12);
}

TEST(Interpolation, CardinalWithTensionOnUniformKeys) {
  // τ = ½: m_0 = ½·10/20, m_1 = ½·4/20, m_2 = ½·(4 − 10)/20 (phantom keys at −10 and 30).
  EXPECT_NEAR(at(kUniform, Interpolation::cardinal, 5), 5 + 0.125 * 10 * 0.25 - 0.125 * 10 * 0.1, 1e-12);
  EXPECT_NEAR(at(kUniform, Interpolation::cardinal, 15), 7 + 0.125 * 10 * 0.1 + 0.125 * 10 * 0.15, 1e-12);
  // τ = 0 is Catmull-Rom; τ = 1 gives zero tangents (smoothstep between keys).
  EXPECT_NEAR(at(kUniform, Interpolation::cardinal, 5, 0.0), 5.375, 1e-12);
  EXPECT_NEAR(at(kUniform, Interpolation::cardinal, 5, 1.0), 5.0, 1e-12);
  EXPECT_NEAR(at(kUniform, Interpolation::cardinal, 2.5, 1.0), 10 * (3 * 0.0625 - 2 * 0.015625), 1e-12);
}

TEST(Interpolation, CardinalOnNonUniformKeysUsesFrameSpacing) {
  // m_0 = ½·8/8, m_1 = ½·0/20 = 0, m_2 = ½·(0 − 8)/32.
  EXPECT_NEAR(at(kNonUniform, Interpolation::cardinal, 2), 4 + 0.125 * 4 * 0.5, 1e-12);
  EXPECT_NEAR(at(kNonUniform, Interpolation::cardinal, 12), 4 + 0.125 * 16 * 0.125, 1e-12);
}

TEST(Interpolation, CardinalHoldIsFlatBetweenEqualKeysAndC1AtTheirEnds) {
  const std::vector<Key> keys = {{0, 0}, {10, 5}, {20, 5}, {30, 0}};
  for (double f = 10; f <= 20; f += 0.25) EXPECT_EQ(at(keys, Interpolation::cardinal_hold, f), 5) << f;
  // Plain cardinal drifts above the held value there (the paper's Figure 14).
  EXPECT_NEAR(at(keys, Interpolation::cardinal, 15), 5.3125, 1e-12);
  // Tangent 0 at key 1: m_0 = ½·5/20 and the segment ends flat.
  EXPECT_NEAR(at(keys, Interpolation::cardinal_hold, 5), 2.5 + 0.125 * 10 * 0.125, 1e-12);
  const double e = 1e-6;
  const double slope_before =
      (at(keys, Interpolation::cardinal_hold, 10) - at(keys, Interpolation::cardinal_hold, 10 - e)) / e;
  EXPECT_NEAR(slope_before, 0.0, 1e-5);
  // Within the tolerance counts as equal; beyond it does not.
  const std::vector<Key> almost = {{0, 0}, {10, 5}, {20, 5 + 1e-12}, {30, 0}};
  EXPECT_EQ(at(almost, Interpolation::cardinal_hold, 15, 0.5, 1e-9), 5);
  EXPECT_NE(at(almost, Interpolation::cardinal_hold, 15, 0.5, 1e-15), 5);
}

TEST(Interpolation, MonotoneMatchesPchipIncludingItsEndSlopes) {
  // δ = (2, −0.5): interior slope 0 (sign change); end slopes by SciPy's _edge_case:
  // d_0 = ((2·4 + 16)·2 − 4·(−0.5)) / 20 = 2.5; d_2 = ((2·16 + 4)·(−0.5) − 16·2) / 20 = −2.5,
  // limited to 3·δ_1 = −1.5 because the slopes change sign.
  EXPECT_NEAR(at(kNonUniform, Interpolation::monotone, 2), 4 + 0.125 * 4 * 2.5, 1e-12);
  EXPECT_NEAR(at(kNonUniform, Interpolation::monotone, 12), 4 + 0.125 * 16 * 1.5, 1e-12);
  // Two keys: linear.
  const std::vector<Key> two = {{0, 1}, {4, 3}};
  EXPECT_NEAR(at(two, Interpolation::monotone, 1), 1.5, 1e-12);
}

TEST(Interpolation, MonotoneNeverOvershootsASegmentsKeys) {
  const std::vector<Key> keys = {{0, 0}, {1, 1}, {3, 1.2}, {4, 5}, {7, 5}, {8, 0}, {12, 0.5}};
  for (size_t i = 0; i + 1 < keys.size(); ++i) {
    const double lo = std::min(keys[i].value, keys[i + 1].value), hi = std::max(keys[i].value, keys[i + 1].value);
    for (int s = 0; s <= 100; ++s) {
      const double f = keys[i].frame + (keys[i + 1].frame - keys[i].frame) * s / 100.0;
      const double v = at(keys, Interpolation::monotone, f);
      EXPECT_GE(v, lo - 1e-12) << f;
      EXPECT_LE(v, hi + 1e-12) << f;
    }
  }
}

// Left and right derivatives of order `order` at frame f, by finite differences.
double derivative(const std::vector<Key>& keys, Interpolation kind, double f, int order, int side) {
  const double e = 1e-4 * side;
  if (order == 1) return (at(keys, kind, f + e) - at(keys, kind, f)) / e;
  return (at(keys, kind, f + 2 * e) - 2 * at(keys, kind, f + e) + at(keys, kind, f)) / (e * e);
}

// A tangent set at a key is the slope the curve leaves and meets it at, for the Hermite kinds
// (sampled with the tangents precomputed or not, and as the exporters' pieces give it); the
// others have no tangents and ignore it.
TEST(Interpolation, ATangentSetAtAKeyIsTheSlopeTheCurveHasThere) {
  const std::vector<Key> plain = {{0, 0}, {10, 5}, {20, 2}, {30, 6}};
  std::vector<Key> set = plain;
  set[1].tangent = 1.5;
  const double e = 1e-5;
  for (const Interpolation kind : {Interpolation::cardinal, Interpolation::cardinal_hold, Interpolation::monotone}) {
    SCOPED_TRACE(interpolation_name(kind));
    EXPECT_TRUE(has_tangents(kind));
    const TrackCurve curve{set, kind, kDefaultTension, 1e-9};
    const std::vector<double> m = curve.tangents();
    ASSERT_EQ(m.size(), 4u);
    EXPECT_EQ(m[1], 1.5);
    EXPECT_EQ(m[2], TrackCurve(plain, kind, kDefaultTension, 1e-9).tangents()[2]) << "the other keys keep theirs";
    const TrackCurve precomputed{set, kind, kDefaultTension, 1e-9, m};
    for (const TrackCurve& c : {curve, precomputed}) {
      EXPECT_NEAR((c.sample(10 + e) - c.sample(10)) / e, 1.5, 1e-3) << "leaving the key";
      EXPECT_NEAR((c.sample(10) - c.sample(10 - e)) / e, 1.5, 1e-3) << "meeting it";
      EXPECT_EQ(c.sample(10), 5) << "still through the key";
    }
    EXPECT_DOUBLE_EQ(curve.piece_at(10).slope0, 1.5);
    EXPECT_DOUBLE_EQ(curve.piece_at(10, true).slope1, 1.5);
    EXPECT_NE(curve.sample(14), TrackCurve(plain, kind, kDefaultTension, 1e-9).sample(14));
  }
  for (const Interpolation kind : {Interpolation::step, Interpolation::linear, Interpolation::bspline}) {
    SCOPED_TRACE(interpolation_name(kind));
    EXPECT_FALSE(has_tangents(kind));
    for (double f = 0; f <= 30; f += 0.5) EXPECT_EQ(at(set, kind, f), at(plain, kind, f)) << f;
  }
}

TEST(Interpolation, Continuity) {
  const std::vector<Key> keys = {{0, 0}, {3, 4}, {10, -2}, {12, 6}, {20, 6}, {25, 1}};
  for (Interpolation kind : kAll) {
    for (size_t k = 1; k + 1 < keys.size(); ++k) {
      const double f = keys[k].frame;
      if (kind != Interpolation::step) {
        EXPECT_NEAR(at(keys, kind, f - 1e-9), at(keys, kind, f + 1e-9), 1e-6)
            << interpolation_name(kind) << " C0 at " << f;
      }
      // The Hermite kinds' tangents are per frame, so they are C1 in frames on any spacing.
      if (kind == Interpolation::cardinal || kind == Interpolation::cardinal_hold || kind == Interpolation::monotone) {
        EXPECT_NEAR(derivative(keys, kind, f, 1, -1), derivative(keys, kind, f, 1, 1), 2e-3)
            << interpolation_name(kind) << " C1 at " << f;
      }
    }
  }
  // The B-spline is C2 in its segment parameter F; with uniform key spacing that is C2 in frames.
  const std::vector<Key> uniform = {{0, 0}, {5, 4}, {10, -2}, {15, 6}, {20, 6}, {25, 1}};
  for (size_t k = 1; k + 1 < uniform.size(); ++k) {
    const double f = uniform[k].frame;
    EXPECT_NEAR(derivative(uniform, Interpolation::bspline, f, 1, -1),
                derivative(uniform, Interpolation::bspline, f, 1, 1), 2e-3)
        << "C1 at " << f;
    EXPECT_NEAR(derivative(uniform, Interpolation::bspline, f, 2, -1),
                derivative(uniform, Interpolation::bspline, f, 2, 1), 5e-2)
        << "C2 at " << f;
  }
}

}  // namespace
}  // namespace mien
