#include "mien/animation/interpolation.hpp"

#include <algorithm>
#include <cmath>

namespace mien {
namespace {

// The segment i with f_i ≤ frame < f_{i+1}, for frame inside the keys' span.
size_t segment_of(std::span<const Key> keys, double frame) {
  const auto after =
      std::upper_bound(keys.begin(), keys.end(), frame, [](double f, const Key& key) { return f < key.frame; });
  const size_t i = size_t(after - keys.begin());
  return std::min(i == 0 ? 0 : i - 1, keys.size() - 2);
}

double hermite(double p0, double p1, double m0, double m1, double h, double t) {
  const double t2 = t * t, t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * p0 + (-2 * t3 + 3 * t2) * p1 + (t3 - 2 * t2 + t) * h * m0 + (t3 - t2) * h * m1;
}

// Cardinal tangent (value per frame) at key k, with the paper's duplicated end points:
// p_{−1} = p_0 at f_0 − h_0 and p_K = p_{K−1} at f_{K−1} + h_{K−2}.
double cardinal_tangent(std::span<const Key> keys, size_t k, double tension) {
  const size_t last = keys.size() - 1;
  const Key before = k == 0 ? Key{keys[0].frame - (keys[1].frame - keys[0].frame), keys[0].value} : keys[k - 1];
  const Key after =
      k == last ? Key{keys[last].frame + (keys[last].frame - keys[last - 1].frame), keys[last].value} : keys[k + 1];
  return (1.0 - tension) * (after.value - before.value) / (after.frame - before.frame);
}

bool held(std::span<const Key> keys, size_t segment, double tolerance) {
  return segment + 1 < keys.size() && std::abs(keys[segment + 1].value - keys[segment].value) <= tolerance;
}

// PCHIP slope at key k, exactly as SciPy's PchipInterpolator (_find_derivatives, _edge_case).
double pchip_slope(std::span<const Key> keys, size_t k) {
  const size_t n = keys.size();
  auto h = [&](size_t i) { return keys[i + 1].frame - keys[i].frame; };
  auto delta = [&](size_t i) { return (keys[i + 1].value - keys[i].value) / h(i); };
  if (n == 2) return delta(0);
  auto sign = [](double x) { return (x > 0) - (x < 0); };
  auto edge = [&](double h0, double h1, double m0, double m1) {
    double d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
    if (sign(d) != sign(m0))
      d = 0.0;
    else if (sign(m0) != sign(m1) && std::abs(d) > std::abs(3 * m0))
      d = 3 * m0;
    return d;
  };
  if (k == 0) return edge(h(0), h(1), delta(0), delta(1));
  if (k == n - 1) return edge(h(n - 2), h(n - 3), delta(n - 2), delta(n - 3));
  const double d0 = delta(k - 1), d1 = delta(k);
  if (sign(d0) != sign(d1) || d0 == 0.0 || d1 == 0.0) return 0.0;
  const double w1 = 2 * h(k) + h(k - 1), w2 = h(k) + 2 * h(k - 1);
  return (w1 + w2) / (w1 / d0 + w2 / d1);
}

}  // namespace

std::vector<double> pchip_slopes(std::span<const Key> keys) {
  std::vector<double> slopes(keys.size(), 0.0);
  if (keys.size() >= 2)
    for (size_t k = 0; k < keys.size(); ++k) slopes[k] = pchip_slope(keys, k);
  return slopes;
}

double hermite_at(const Key& a, const Key& b, double m0, double m1, double frame) {
  const double h = b.frame - a.frame;
  return hermite(a.value, b.value, m0, m1, h, (frame - a.frame) / h);
}

bool has_tangents(Interpolation kind) {
  return kind == Interpolation::cardinal || kind == Interpolation::cardinal_hold || kind == Interpolation::monotone;
}

std::vector<double> TrackCurve::tangents() const {
  const size_t n = keys.size();
  std::vector<double> out;
  if (n < 2) return out;
  switch (interpolation) {
    case Interpolation::cardinal:
      for (size_t k = 0; k < n; ++k) out.push_back(cardinal_tangent(keys, k, tension));
      break;
    case Interpolation::cardinal_hold:
      for (size_t k = 0; k < n; ++k) {
        const bool borders_hold = (k > 0 && held(keys, k - 1, hold_tolerance)) || held(keys, k, hold_tolerance);
        out.push_back(borders_hold ? 0.0 : cardinal_tangent(keys, k, tension));
      }
      break;
    case Interpolation::monotone:
      out = pchip_slopes(keys);
      break;
    default:
      return out;
  }
  // A tangent set at a key wins (a held stretch of cardinal-hold stays flat all the same).
  for (size_t k = 0; k < n; ++k)
    if (keys[k].tangent) out[k] = *keys[k].tangent;
  return out;
}

double TrackCurve::sample(double frame) const {
  const size_t n = keys.size();
  if (n == 0) return 0.0;
  if (n == 1 || frame <= keys.front().frame) return keys.front().value;
  if (frame >= keys.back().frame) return keys.back().value;
  const size_t i = segment_of(keys, frame);
  const Key& a = keys[i];
  const Key& b = keys[i + 1];
  const double h = b.frame - a.frame;
  const double t = (frame - a.frame) / h;
  // Tangents set at keys, with none precomputed: all of them, computed here once.
  std::vector<double> own;
  std::span<const double> key_tangents = this->key_tangents;
  if (key_tangents.empty() && has_tangents(interpolation) &&
      std::any_of(keys.begin(), keys.end(), [](const Key& k) { return k.tangent.has_value(); })) {
    own = tangents();
    key_tangents = own;
  }
  switch (interpolation) {
    case Interpolation::step:
      return a.value;
    case Interpolation::linear:
      return a.value + t * (b.value - a.value);
    case Interpolation::bspline: {
      // Phantom control points p_{−1} = 2p_0 − p_1 and p_K = 2p_{K−1} − p_{K−2} make the curve
      // start at the first key and end at the last.
      auto p = [&](long k) {
        if (k < 0) return 2 * keys[0].value - keys[1].value;
        if (k >= long(n)) return 2 * keys[n - 1].value - keys[n - 2].value;
        return keys[size_t(k)].value;
      };
      const long k = long(i);
      const double t2 = t * t, t3 = t2 * t, u = 1 - t;
      return (u * u * u * p(k - 1) + (3 * t3 - 6 * t2 + 4) * p(k) + (-3 * t3 + 3 * t2 + 3 * t + 1) * p(k + 1) +
              t3 * p(k + 2)) /
             6.0;
    }
    case Interpolation::cardinal:
      if (!key_tangents.empty()) return hermite(a.value, b.value, key_tangents[i], key_tangents[i + 1], h, t);
      return hermite(a.value, b.value, cardinal_tangent(keys, i, tension), cardinal_tangent(keys, i + 1, tension), h,
                     t);
    case Interpolation::cardinal_hold: {
      if (held(keys, i, hold_tolerance)) return a.value;
      if (!key_tangents.empty()) return hermite(a.value, b.value, key_tangents[i], key_tangents[i + 1], h, t);
      // A key bordering a held segment has a zero tangent, so the curve meets the hold C1.
      auto tangent = [&](size_t k) {
        const bool borders_hold = (k > 0 && held(keys, k - 1, hold_tolerance)) || held(keys, k, hold_tolerance);
        return borders_hold ? 0.0 : cardinal_tangent(keys, k, tension);
      };
      return hermite(a.value, b.value, tangent(i), tangent(i + 1), h, t);
    }
    case Interpolation::monotone:
      if (!key_tangents.empty()) return hermite(a.value, b.value, key_tangents[i], key_tangents[i + 1], h, t);
      return hermite(a.value, b.value, pchip_slope(keys, i), pchip_slope(keys, i + 1), h, t);
  }
  return a.value;
}

double HermitePiece::value(double frame) const {
  if (!(frame1 > frame0)) return value0;
  const double h = frame1 - frame0;
  return hermite(value0, value1, slope0, slope1, h, std::clamp((frame - frame0) / h, 0.0, 1.0));
}

double HermitePiece::slope(double frame) const {
  if (!(frame1 > frame0)) return 0.0;
  const double h = frame1 - frame0, t = std::clamp((frame - frame0) / h, 0.0, 1.0);
  // d/dframe of hermite(): the basis functions' derivatives over h.
  const double t2 = t * t;
  return ((6 * t2 - 6 * t) * value0 + (-6 * t2 + 6 * t) * value1) / h + (3 * t2 - 4 * t + 1) * slope0 +
         (3 * t2 - 2 * t) * slope1;
}

std::pair<double, double> HermitePiece::range(double a, double b) const {
  double lo = std::min(value(a), value(b)), hi = std::max(value(a), value(b));
  if (!(frame1 > frame0)) return {lo, hi};
  // The slope is a quadratic in t: A t² + B t + C, with the coefficients of slope() times h.
  const double h = frame1 - frame0;
  const double A = 6 * value0 - 6 * value1 + 3 * h * slope0 + 3 * h * slope1;
  const double B = -6 * value0 + 6 * value1 - 4 * h * slope0 - 2 * h * slope1;
  const double C = h * slope0;
  auto consider = [&](double t) {
    const double f = frame0 + t * h;
    if (t > 0.0 && t < 1.0 && f > a && f < b) {
      const double v = value(f);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  };
  if (std::abs(A) < 1e-15) {
    if (std::abs(B) > 1e-15) consider(-C / B);
  } else if (const double d = B * B - 4 * A * C; d >= 0) {
    consider((-B + std::sqrt(d)) / (2 * A));
    consider((-B - std::sqrt(d)) / (2 * A));
  }
  return {lo, hi};
}

HermitePiece TrackCurve::piece_at(double frame, bool before) const {
  const size_t n = keys.size();
  auto constant = [](double f0, double f1, double v) { return HermitePiece{f0, f1, v, v, 0.0, 0.0}; };
  if (n == 0) return constant(frame, frame, 0.0);
  if (n == 1) return constant(frame, frame, keys[0].value);
  if (frame < keys.front().frame || (before && frame == keys.front().frame))
    return constant(frame, frame, keys.front().value);
  if (frame > keys.back().frame || (!before && frame == keys.back().frame))
    return constant(frame, frame, keys.back().value);
  size_t i = segment_of(keys, frame);
  if (before && i > 0 && frame == keys[i].frame) --i;
  const Key& a = keys[i];
  const Key& b = keys[i + 1];
  const double h = b.frame - a.frame;
  auto slopes = [&](double m0, double m1) { return HermitePiece{a.frame, b.frame, a.value, b.value, m0, m1}; };
  switch (interpolation) {
    case Interpolation::step:
      return constant(a.frame, b.frame, a.value);
    case Interpolation::linear: {
      const double m = (b.value - a.value) / h;
      return slopes(m, m);
    }
    case Interpolation::bspline: {
      // The segment's cubic from its B-spline control points: ends (p₋ + 4p₀ + p₊)/6 and
      // slopes (p₊ − p₋)/2 per unit of the segment's parameter, over h per frame.
      auto p = [&](long k) {
        if (k < 0) return 2 * keys[0].value - keys[1].value;
        if (k >= long(n)) return 2 * keys[n - 1].value - keys[n - 2].value;
        return keys[size_t(k)].value;
      };
      const long k = long(i);
      return HermitePiece{a.frame,
                          b.frame,
                          (p(k - 1) + 4 * p(k) + p(k + 1)) / 6,
                          (p(k) + 4 * p(k + 1) + p(k + 2)) / 6,
                          (p(k + 1) - p(k - 1)) / (2 * h),
                          (p(k + 2) - p(k)) / (2 * h)};
    }
    case Interpolation::cardinal_hold:
      if (held(keys, i, hold_tolerance)) return constant(a.frame, b.frame, a.value);
      [[fallthrough]];
    case Interpolation::cardinal:
    case Interpolation::monotone: {
      const std::vector<double> computed = key_tangents.empty() ? tangents() : std::vector<double>{};
      const std::span<const double> m = key_tangents.empty() ? std::span<const double>(computed) : key_tangents;
      return slopes(m[i], m[i + 1]);
    }
  }
  return constant(a.frame, b.frame, a.value);
}

std::optional<Interpolation> parse_interpolation(std::string_view name) {
  for (Interpolation i : {Interpolation::step, Interpolation::linear, Interpolation::bspline, Interpolation::cardinal,
                          Interpolation::cardinal_hold, Interpolation::monotone})
    if (interpolation_name(i) == name) return i;
  return std::nullopt;
}

std::string_view interpolation_name(Interpolation interpolation) {
  switch (interpolation) {
    case Interpolation::step:
      return "step";
    case Interpolation::linear:
      return "linear";
    case Interpolation::bspline:
      return "bspline";
    case Interpolation::cardinal:
      return "cardinal";
    case Interpolation::cardinal_hold:
      return "cardinal-hold";
    case Interpolation::monotone:
      return "monotone";
  }
  return "linear";
}

}  // namespace mien
