// In-betweening of one parameter track: the curve through its key frames.
// Keys (f_i, p_i) have strictly increasing frames. On segment i, h_i = f_{i+1} − f_i and
// F = (f − f_i) / h_i. Before the first key the curve holds the first value, after the last
// the last; one key is a constant.
#pragma once

#include <optional>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

namespace mien {

enum class Interpolation {
  step,           // p_i
  linear,         // p_i + F (p_{i+1} − p_i)                       (the paper's eq. 2)
  bspline,        // uniform cubic B-spline through phantom end points (paper §4.2)
  cardinal,       // cubic Hermite, tangents (1−τ)(p_{i+1} − p_{i−1}) / (f_{i+1} − f_{i−1})
  cardinal_hold,  // cardinal, but flat between equal keys (the paper's modified spline, §6)
  monotone,       // PCHIP (Fritsch–Carlson / Fritsch–Butland), as SciPy and MATLAB
};

std::optional<Interpolation> parse_interpolation(std::string_view name);  // "cardinal-hold", …
std::string_view interpolation_name(Interpolation interpolation);

inline constexpr double kDefaultTension = 0.5;
// cardinal-hold treats two keys as equal when they differ by at most this fraction of the
// parameter's range.
inline constexpr double kHoldTolerance = 1e-9;

struct Key {
  double frame = 0.0;
  double value = 0.0;
  // A slope (value per frame) set at this key: the Hermite kinds (cardinal, cardinal-hold,
  // monotone) use it in place of the one they compute; the others have no tangents.
  std::optional<double> tangent = std::nullopt;
};
// Whether `kind` is a cubic Hermite whose key tangents can be set.
bool has_tangents(Interpolation kind);

// The monotone curve's slope (value per frame) at every key, for callers that precompute it.
std::vector<double> pchip_slopes(std::span<const Key> keys);
// The cubic Hermite between (f0, p0) and (f1, p1) with slopes m0, m1, at `frame`.
double hermite_at(const Key& a, const Key& b, double m0, double m1, double frame);

// One stretch of a curve as a cubic Hermite: its ends' values and slopes (value per frame).
// Every kind but step is one cubic between keys, so a piece is exact there; a step piece, and
// the flat stretches before the first key and after the last, are constants. Exporters use it
// to write a curve's exact tangents at any frame (glTF CUBICSPLINE).
struct HermitePiece {
  double frame0 = 0.0, frame1 = 0.0;  // frame0 < frame1, or equal (a constant)
  double value0 = 0.0, value1 = 0.0;
  double slope0 = 0.0, slope1 = 0.0;

  double value(double frame) const;
  double slope(double frame) const;
  // The least and greatest value over [a, b] (within the piece), from the cubic's turning points.
  std::pair<double, double> range(double a, double b) const;
};

struct TrackCurve {
  std::span<const Key> keys;  // strictly increasing frames, at least one
  Interpolation interpolation = Interpolation::cardinal_hold;
  double tension = kDefaultTension;  // cardinal kinds, 0..1
  double hold_tolerance = 0.0;       // cardinal-hold: kHoldTolerance × (max − min)
  // The Hermite kinds' tangent at each key (value per frame), precomputed by tangents() for
  // curves sampled many times; empty: computed at each sample.
  std::span<const double> key_tangents = {};

  double sample(double frame) const;
  // The tangent at every key for cardinal, cardinal-hold and monotone (empty for the others).
  std::vector<double> tangents() const;
  // The piece of the curve that holds just after `frame` (or, with `before`, just before it):
  // at a key, the segment that starts (ends) there.
  HermitePiece piece_at(double frame, bool before = false) const;
};

}  // namespace mien
