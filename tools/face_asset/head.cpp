// The head, neck and shoulders (one grid on a distance field), the hair and the ears.
#include "face_builder.hpp"

#include <algorithm>

namespace face_asset {

void FaceBuilder::add_head_and_neck() {
  const auto& oval = lm_.face_oval;
  const size_t columns = oval.size();
  const vec3 face_direction = face_centre_direction();
  // Each oval point's place around the neck, by its share of the oval's length: the forehead's
  // middle goes to the back of the neck, the chin to the front, the sides to the sides.
  std::vector<float> along(columns + 1, 0.0f);
  for (size_t i = 1; i <= columns; ++i)
    along[i] = along[i - 1] + glm::distance(point(oval[i - 1]), point(oval[i % columns]));
  std::vector<std::vector<uint32_t>> grid(kHeadRows + kNeckRows + kShirtRows + 1);
  // Where the face's skin leaves each oval point: the grid starts out along it, so that the
  // seam between the face and the head has no crease.
  std::map<uint32_t, vec3> inward_sum;
  std::map<uint32_t, int> inward_count;
  const std::set<uint32_t> on_oval(oval.begin(), oval.end());
  for (const auto& t : mask_triangles_)
    for (int k = 0; k < 3; ++k)
      for (int j = 1; j < 3; ++j) {
        const uint32_t a = t[size_t(k)], b = t[size_t((k + j) % 3)];
        if (on_oval.count(a) && !on_oval.count(b)) {
          inward_sum[a] += point(b);
          ++inward_count[a];
        }
      }
  // The way each column leaves its oval point: across the oval, in the plane of the face's skin
  // there (its normal from the mask's triangles, the oval's tangent from its neighbours), and
  // away from the face. Taken from the mask's irregular triangles alone, neighbouring columns
  // left at angles 30° apart, twisting the grid's first rows into a ridge along the jaw.
  std::map<uint32_t, vec3> mask_normal;
  for (const auto& t : mask_triangles_) {
    const vec3 n = glm::cross(point(t[1]) - point(t[0]), point(t[2]) - point(t[0]));
    for (uint32_t v : t)
      if (on_oval.count(v)) mask_normal[v] += n;
  }
  std::vector<vec3> leaving_directions(columns);
  for (size_t i = 0; i < columns; ++i) {
    const uint32_t p = oval[i];
    const vec3 tangent = point(oval[(i + 1) % columns]) - point(oval[(i + columns - 1) % columns]);
    vec3 across = glm::normalize(glm::cross(tangent, mask_normal[p]));
    const vec3 outward = inward_count[p] > 0 ? point(p) - inward_sum[p] / float(inward_count[p]) : across;
    if (glm::dot(across, outward) < 0.0f) across = -across;
    leaving_directions[i] = across;
  }
  {  // and once more smoothly around the oval
    std::vector<vec3> smoothed(columns);
    for (size_t i = 0; i < columns; ++i)
      smoothed[i] = glm::normalize(leaving_directions[(i + columns - 1) % columns] + 2.0f * leaving_directions[i] +
                                   leaving_directions[(i + 1) % columns]);
    leaving_directions = smoothed;
  }
  for (size_t i = 0; i <= columns; ++i) {
    // Column `columns` repeats column 0 with new points (welded to them) for the texture's seam.
    const uint32_t oval_point = oval[i % columns];
    const float around = kPi * (1.0f - 2.0f * along[i] / along[columns]);  // π back, 0 front
    const vec3 heading(std::sin(around), 0.0f, std::cos(around));
    const float seam_side = i == columns ? -1.0f : 1.0f;
    // The neck's top: low in front (the throat), high at the back (the nape).
    const vec3 neck_top = neck_surface(kNeckTopMiddle - kNeckTopTilt * std::cos(around), heading);
    const vec3 oval_q = (point(oval_point) - kSkullCenter) / kSkullAxes, top_q = (neck_top - kSkullCenter) / kSkullAxes;
    const float oval_radius = glm::length(oval_q);
    const Arc arc = Arc::away_from(oval_q / oval_radius, glm::normalize(top_q), face_direction);
    const vec3 arc_end_hit = body_surface(kSkullCenter, glm::normalize(arc.at(1.0f) * kSkullAxes));
    const float length = std::abs(arc.angle) * 10.0f;  // cm, roughly: the skull's mean radius is about 10
    const float blend = std::min(0.5f, 3.0f / length);
    const vec3 leaving = leaving_directions[i % columns];
    // The path over the skull, from the oval point onto the field and to the neck's top.
    std::vector<vec3> path(size_t(kHeadRows) + 1, point(oval_point));
    for (int r = 1; r <= kHeadRows; ++r) {
      const float t = float(r) / kHeadRows;
      const vec3 d = arc.at(t);
      const vec3 hit = body_surface(kSkullCenter, glm::normalize(d * kSkullAxes));
      const float hit_radius = glm::length((hit - kSkullCenter) / kSkullAxes);
      vec3& q = path[size_t(r)];
      q = kSkullCenter + kSkullAxes * d * glm::mix(oval_radius, hit_radius, smoothstep(0.0f, blend, t));
      q += (neck_top - arc_end_hit) * smoothstep(1.0f - blend, 1.0f, t);
    }
    // Bent near the oval so that it leaves the way the face's skin does: the path plus
    // (leaving − its own first direction)·s·(1 − s/L)², whose slope at the oval is `leaving` and
    // which fades to nothing by L = kSeamBlend. (Mixing toward a straight continuation of the
    // face instead carried the first rows out past the jaw's angle and back: a ridge.)
    vec3 first_direction = leaving;
    for (size_t r = 1; r < path.size(); ++r)
      if (glm::distance(path[r], path[0]) > 0.3f) {
        first_direction = glm::normalize(path[r] - path[0]);
        break;
      }
    grid[0].push_back(oval_point);
    for (int r = 1; r <= kHeadRows; ++r) {
      Point p;
      const float out = glm::distance(path[size_t(r)], path[0]);
      const float fade = std::max(0.0f, 1.0f - out / kSeamBlend);
      p.position = path[size_t(r)] + (leaving - first_direction) * out * fade * fade;
      p.uv = scalp_uv(p.position, seam_side);
      grid[size_t(r)].push_back(asset_.add_point(p));
    }
    // Down the neck to the collar line, then the shirt to the cut.
    const float collar = kCollarMiddle - kCollarTilt * std::cos(around);
    const vec3 first = neck_surface(neck_top.y, heading);
    for (int r = 1; r <= kNeckRows + kShirtRows; ++r) {
      const float y = r <= kNeckRows ? glm::mix(neck_top.y, collar, float(r) / kNeckRows)
                                     : glm::mix(collar, kBustCut, float(r - kNeckRows) / kShirtRows);
      Point p;
      p.position =
          neck_surface(y, heading) + (neck_top - first) * (1.0f - smoothstep(0.0f, 0.3f, float(r) / kNeckRows));
      p.uv = scalp_uv(p.position, seam_side);
      grid[size_t(kHeadRows + r)].push_back(asset_.add_point(p));
    }
    // Smooth the column along its length (Taubin's λ|μ steps, which do not shrink it), so that
    // the blends toward the face and into the neck leave no ripple; the oval and the collar stay.
    for (int pass = 0; pass < kColumnSmoothing; ++pass)
      for (float factor : {0.5f, -0.53f}) {
        std::vector<vec3> moved;
        const size_t last = size_t(kHeadRows + kNeckRows);
        for (size_t r = 1; r < last; ++r) {
          const vec3 here = point(grid[r][i]);
          moved.push_back(here + factor * (0.5f * (point(grid[r - 1][i]) + point(grid[r + 1][i])) - here));
        }
        for (size_t r = 1; r < last; ++r) asset_.points[grid[r][i]].position = moved[r - 1];
      }
    // Even out the rows over the head by length along the column: the blend toward the face
    // crowds them under the jaw, and rows a millimetre apart between columns a centimetre apart
    // make slivers whose normals turn sharply at the smallest waviness (the ridge along the jaw).
    {
      const size_t last = size_t(kHeadRows);
      std::vector<vec3> line;
      std::vector<float> walked(1, 0.0f);
      for (size_t r = 0; r <= last; ++r) {
        line.push_back(point(grid[r][i]));
        if (r > 0) walked.push_back(walked.back() + glm::distance(line[r - 1], line[r]));
      }
      size_t segment = 0;
      for (size_t r = 1; r < last; ++r) {
        const float target = walked.back() * float(r) / float(last);
        while (segment + 2 < walked.size() && walked[segment + 1] < target) ++segment;
        const float span = walked[segment + 1] - walked[segment];
        const float f = span > 0.0f ? (target - walked[segment]) / span : 0.0f;
        asset_.points[grid[r][i]].position = glm::mix(line[segment], line[segment + 1], f);
      }
    }
    for (size_t r = 1; r < grid.size(); ++r) asset_.points[grid[r][i]].uv = scalp_uv(point(grid[r][i]), seam_side);
    // The bend: from the cut (with the body) up the neck to kBendAboveNeck cm past its top (with
    // the head), by quadratic Bernstein weights of the way up, u: body (1 − u)², neck 2u(1 − u),
    // head u². Spread over the whole neck, so that looking up stretches its front evenly.
    {
      std::vector<float> from_cut(grid.size(), 0.0f);
      for (size_t r = grid.size() - 1; r-- > 0;)
        from_cut[r] = from_cut[r + 1] + glm::distance(point(grid[r][i]), point(grid[r + 1][i]));
      const float bend = std::min(from_cut[size_t(kHeadRows)] + kBendAboveNeck, from_cut[1]);
      for (size_t r = 1; r < grid.size(); ++r) {
        const float up = std::clamp(from_cut[r] / bend, 0.0f, 1.0f);
        Point& q = asset_.points[grid[r][i]];
        q.body_weight = (1.0f - up) * (1.0f - up);
        q.head_share = up * up;
      }
    }
    // The jaw's pull fades over kJawFade cm along the column (under the chin, on into the neck):
    // slowly enough that an open jaw, which swings the chin back, compresses the skin under it
    // without folding it.
    float walked = 0.0f;
    for (size_t r = 1; r < grid.size(); ++r) {
      walked += glm::distance(point(grid[r][i]), point(grid[r - 1][i]));
      asset_.points[grid[r][i]].jaw_weight =
          asset_.points[oval_point].jaw_weight * (1.0f - smoothstep(0.0f, kJawFade, walked));
    }
  }
  // The columns from the forehead's and the chin's middle run down the middle: exactly, so that
  // rounding leaves the head symmetric.
  for (size_t middle : {size_t(0), columns / 2, columns})
    for (size_t r = 1; r < grid.size(); ++r) asset_.points[grid[r][middle]].position.x = 0.0f;
  // Welded copies: the seam column's points are copies of column 0's.
  for (size_t r = 1; r < grid.size(); ++r) asset_.points[grid[r][columns]].weld_with = int(grid[r][0]);

  SurfaceBuild head{"head", {"head", kSkinColor, "scalp.png", true, 0.2f, 0.6f}, {}, {}};
  SurfaceBuild shirt{"shirt", {"shirt", kShirtColor, "", false, 0.08f, 0.9f}, {}, {}};
  for (size_t r = 0; r + 1 < grid.size(); ++r) {
    SurfaceBuild& target = r >= size_t(kHeadRows + kNeckRows) ? shirt : head;
    add_grid(target, asset_, {grid[r], grid[r + 1]}, [&](size_t, size_t c) { return body_normal(point(grid[r][c])); });
  }
  // Scalp UVs in the head surface; the oval points keep their face UVs in the skin surface.
  for (const auto& t : head.triangles)
    for (uint32_t v : t)
      if (grid[0].end() != std::find(grid[0].begin(), grid[0].end(), v)) head.uv_override[v] = scalp_uv(point(v));
  // The cut: a flat ellipse under the shirt.
  Point centre;
  centre.position = vec3(0.0f, kBustCut, neck_section(kBustCut).z);
  centre.body_weight = 1.0f;  // the cut, like the rim around it, is the body's
  centre.head_share = 0.0f;
  const uint32_t centre_id = asset_.add_point(centre);
  const auto& rim = grid.back();
  for (size_t c = 0; c + 1 < rim.size(); ++c)
    add_triangle(shirt, asset_, centre_id, rim[c], rim[c + 1], vec3(0, -1, 0));
  asset_.surfaces.push_back(std::move(head));
  asset_.surfaces.push_back(std::move(shirt));
}

void FaceBuilder::add_hair() {
  const SkinSampler skin(asset_, {&asset_.surface("skin"), &asset_.surface("head")});
  // A point kept `thickness` cm off the skin, above the skull's surface toward skull_direction.
  auto hair_point = [&](vec3 skull_direction, float thickness) {
    const vec3 ray = glm::normalize(skull_direction * kSkullAxes);
    const auto crossing = skin.outermost(kSkullCenter, ray);
    if (!crossing) return body_surface(kSkullCenter, ray) + thickness * ray;  // not over the skin: cannot happen
    return crossing->first + thickness * crossing->second;
  };
  std::vector<std::vector<uint32_t>> grid(kHairRings + 2);
  Point crown;
  crown.position = hair_point(vec3(0, 1, 0), kHairTop);
  crown.uv = vec2(0.5f, 0.0f);
  const uint32_t crown_id = asset_.add_point(crown);
  for (int k = 0; k <= kHairSpokes; ++k) {
    const float azimuth = -kPi + 2.0f * kPi * float(k) / kHairSpokes;
    auto direction = [&](float elevation) {
      return vec3(std::cos(elevation) * std::sin(azimuth), std::sin(elevation),
                  std::cos(elevation) * std::cos(azimuth));
    };
    // Down the spoke to where the hair ends: the hairline, or the face's edge.
    auto hair_here = [&](float elevation) {
      const vec3 d = direction(elevation);
      return hair_amount(body_surface(kSkullCenter, glm::normalize(d * kSkullAxes))) >= 0.5f;
    };
    float lo = -0.5f * kPi, hi = 0.5f * kPi;  // hair at hi, none at lo
    for (float e = 0.5f * kPi; e > -0.5f * kPi; e -= 0.02f)
      if (!hair_here(e)) {
        lo = e;
        hi = e + 0.02f;
        break;
      }
    for (int step = 0; step < 30; ++step) {
      const float mid = 0.5f * (lo + hi);
      (hair_here(mid) ? hi : lo) = mid;
    }
    const float edge = hi;
    for (int m = 1; m <= kHairRings + 1; ++m) {
      const float elevation = m <= kHairRings ? glm::mix(0.5f * kPi, edge, float(m) / kHairRings) : edge - 0.01f;
      const float from_edge = float(kHairRings - m) / kHairRings;
      const float thickness = m > kHairRings ? -kHairTuck : hair_thickness(azimuth, elevation, from_edge);
      Point p;
      p.position = hair_point(direction(elevation), thickness);
      if (k == 0 || k == kHairSpokes / 2 || k == kHairSpokes) p.position.x = 0.0f;  // the middle, exactly
      p.uv = vec2(0.5f + azimuth / (2.0f * kPi), 0.5f - elevation / kPi);
      grid[size_t(m)].push_back(asset_.add_point(p));
    }
  }
  for (int m = 1; m <= kHairRings + 1; ++m)
    asset_.points[grid[size_t(m)].back()].weld_with = int(grid[size_t(m)].front());
  SurfaceBuild hair{"hair", {"hair", kHairColor, "scalp.png", false, 0.6f, 0.5f}, {}, {}};
  for (size_t k = 0; k + 1 < grid[1].size(); ++k) {
    const vec3 a = point(grid[1][k]);
    add_triangle(hair, asset_, crown_id, grid[1][k], grid[1][k + 1], a - kSkullCenter);
  }
  for (size_t m = 1; m + 1 < grid.size(); ++m)
    add_grid(hair, asset_, {grid[m], grid[m + 1]}, [&](size_t, size_t c) { return point(grid[m][c]) - kSkullCenter; });
  asset_.surfaces.push_back(std::move(hair));
}

vec3 FaceBuilder::face_centre_direction() const {
  vec3 sum(0.0f);
  for (uint32_t o : lm_.face_oval) sum += glm::normalize((point(o) - kSkullCenter) / kSkullAxes);
  return glm::normalize(sum);
}

bool FaceBuilder::inside_face(vec3 d, vec3 face) const {
  const vec3 side = glm::normalize(glm::cross(vec3(0, 1, 0), face)), up = glm::cross(face, side);
  auto polar = [&](vec3 x) {
    return vec2(std::atan2(glm::dot(x, up), glm::dot(x, side)), std::acos(std::clamp(glm::dot(x, face), -1.0f, 1.0f)));
  };
  const vec2 q = polar(glm::normalize(d));
  // The oval's angle from the face's centre at q's bearing, interpolated between the two oval
  // points either side of it.
  const auto& oval = lm_.face_oval;
  float oval_angle = 0.0f;
  for (size_t i = 0; i < oval.size(); ++i) {
    const vec2 a = polar(glm::normalize((point(oval[i]) - kSkullCenter) / kSkullAxes));
    const vec2 b = polar(glm::normalize((point(oval[(i + 1) % oval.size()]) - kSkullCenter) / kSkullAxes));
    auto wrap = [](float x) { return x > kPi ? x - 2.0f * kPi : (x < -kPi ? x + 2.0f * kPi : x); };
    const float span = wrap(b.x - a.x), into = wrap(q.x - a.x);
    if (span == 0.0f) continue;
    const float f = into / span;
    if (f >= 0.0f && f <= 1.0f) {
      oval_angle = glm::mix(a.y, b.y, f);
      break;
    }
  }
  return q.y < oval_angle;
}

float FaceBuilder::smooth_min(float a, float b, float k) {
  const float h = std::clamp(0.5f + 0.5f * (b - a) / k, 0.0f, 1.0f);
  return glm::mix(b, a, h) - k * h * (1.0f - h);
}

float FaceBuilder::ellipsoid_distance(vec3 p, vec3 centre, vec3 axes) {  // Quilez's bound
  const vec3 q = (p - centre) / axes;
  const float k0 = glm::length(q), k1 = glm::length(q / axes);
  return k1 > 0.0f ? k0 * (k0 - 1.0f) / k1 : -std::min(axes.x, std::min(axes.y, axes.z));
}

FaceBuilder::NeckSection FaceBuilder::neck_section(float y) {
  const float down = std::clamp((kNeckTopMiddle - y) / (kNeckTopMiddle - kBustCut), 0.0f, 1.0f);
  const float shoulder = smoothstep(kShoulderStart, kBustCut, y);
  // An adult's neck: about 38 cm around at its narrowest (docs/model.md, "Proportions").
  return {glm::mix(-5.2f, -4.2f, down), 6.0f + 0.4f * down + 6.0f * shoulder * shoulder,
          5.3f + 0.4f * down + 1.2f * shoulder * shoulder};
}

float FaceBuilder::body_distance(vec3 p) {
  const vec3 skull_axes = p.y < kSkullCenter.y ? vec3(kSkullAxes.x, kSkullLowerAxis, kSkullAxes.z) : kSkullAxes;
  const float skull = ellipsoid_distance(p, kSkullCenter, skull_axes);
  const float jaw = ellipsoid_distance(p, kJawCentre, kJawAxes);
  const NeckSection s = neck_section(p.y);
  const float across = glm::length(vec2(p.x / s.half_width, (p.z - s.z) / s.half_depth));
  const float neck = std::max((across - 1.0f) * std::min(s.half_width, s.half_depth), p.y - kNeckInsideSkull);
  return smooth_min(smooth_min(skull, jaw, kJunctionRadius), neck, kJunctionRadius);
}

vec3 FaceBuilder::body_normal(vec3 p) {
  constexpr float h = 0.01f;
  const vec3 n(body_distance(p + vec3(h, 0, 0)) - body_distance(p - vec3(h, 0, 0)),
               body_distance(p + vec3(0, h, 0)) - body_distance(p - vec3(0, h, 0)),
               body_distance(p + vec3(0, 0, h)) - body_distance(p - vec3(0, 0, h)));
  return glm::normalize(n);
}

vec3 FaceBuilder::body_surface(vec3 origin, vec3 direction) {
  constexpr float kStep = 0.25f, kFar = 60.0f;
  float inside = 0.0f, outside = kStep;
  while (outside < kFar && body_distance(origin + outside * direction) < 0.0f) {
    inside = outside;
    outside += kStep;
  }
  for (int k = 0; k < 24; ++k) {
    const float mid = 0.5f * (inside + outside);
    (body_distance(origin + mid * direction) < 0.0f ? inside : outside) = mid;
  }
  return origin + 0.5f * (inside + outside) * direction;
}

vec2 FaceBuilder::scalp_uv(vec3 p, float seam_side) {
  const vec3 q = glm::normalize((p - kSkullCenter) / kSkullAxes);
  const float x = std::abs(q.x) < 1e-6f ? seam_side * 1e-6f : q.x;
  return vec2(0.5f + std::atan2(x, q.z) / (2.0f * kPi), 0.5f - std::asin(std::clamp(q.y, -1.0f, 1.0f)) / kPi);
}

vec3 FaceBuilder::scalp_point(vec2 uv) {
  const float azimuth = (uv.x - 0.5f) * 2.0f * kPi, elevation = (0.5f - uv.y) * kPi;
  const vec3 q(std::cos(elevation) * std::sin(azimuth), std::sin(elevation), std::cos(elevation) * std::cos(azimuth));
  return body_surface(kSkullCenter, glm::normalize(q * kSkullAxes));
}

float FaceBuilder::hair_amount(vec3 p) {
  // The hairline's height around the head, from the back: low at the nape, up and over the ear,
  // down in front of it (the sideburn), up at the temple and across the forehead, where its
  // corners recede a little (a man's hairline is an arc, not a straight fringe).
  const float z = p.z, across = std::abs(p.x);
  float line = -3.0f + 8.0f * smoothstep(-9.5f, -6.0f, z);
  line -= 2.4f * smoothstep(-3.2f, -1.2f, z);
  line += 4.4f * smoothstep(-0.6f, 2.2f, z);
  line += 0.5f * smoothstep(2.5f, 4.5f, across) * smoothstep(0.5f, 2.5f, z);
  return smoothstep(line - 0.3f, line + 0.3f, p.y);
}

// How thick the hair stands off the scalp at a spoke's azimuth (0 the front, ±π the back) and
// elevation: fullest on top and at the crown, close at the sides over the ears, and thinning to
// almost nothing at the hairline, where it grows out of the skin.
float FaceBuilder::hair_thickness(float azimuth, float elevation, float from_edge) {
  const float front_back = std::cos(azimuth) * std::cos(azimuth);
  const float full = glm::mix(kHairSides, kHairTop, std::max(0.0f, std::sin(elevation))) * (0.8f + 0.2f * front_back);
  return glm::mix(kHairEdge, full, smoothstep(0.0f, 0.4f, from_edge));
}

void FaceBuilder::add_ear(int side) {
  const float sx = side == 0 ? -1.0f : 1.0f;
  constexpr int kRings = 18, kSegments = 44;
  const float lean = kEarInclination, stand = std::tan(kEarProtrusion);
  auto bump = [](float x, float centre, float width) {
    return std::exp(-(x - centre) * (x - centre) / (width * width));
  };
  std::vector<std::vector<uint32_t>> grid;
  for (int r = 0; r <= kRings; ++r) {
    const float t = float(r) / kRings;  // 0 at the centre, 1 at the rim
    std::vector<uint32_t> ids;
    for (int k = 0; k < kSegments; ++k) {
      const float theta = 2.0f * kPi * float(k) / kSegments;
      const float up = std::sin(theta), forward = std::cos(theta);  // forward: toward the face
      // Outline: taller than wide, fuller at the top, the lobe narrower below.
      const float half_width = kEarSize.x * (1.0f + 0.14f * up);
      const vec2 unit(t * forward, t * up);  // in the outline's own units, ±1 at its edge
      const float a = half_width * unit.x, b = kEarSize.y * unit.y;
      // Standing off the head: nothing at the front edge (where it joins the head over the
      // tragus), rising toward the back at the protrusion's angle.
      const float behind = std::max(0.0f, 0.5f - 0.5f * a / kEarSize.x - 0.12f) * 2.0f * kEarSize.x;
      float out = -0.15f + stand * behind;
      // The relief, from the rim in: the helix's rolled rim (which curls back toward the head at
      // its very edge), the scapha's groove inside it, the antihelix's ridge, and the concha's
      // bowl in front of it with the tragus as its front lip. The lobe below has none of them.
      const float lobe = smoothstep(-0.45f, -0.8f, up);
      const float upper_back = smoothstep(0.45f, -0.35f, forward) * (1.0f - lobe);
      out += (0.3f * bump(t, 0.9f, 0.07f) - 0.22f * smoothstep(0.95f, 1.0f, t)) * (1.0f - 0.7f * lobe);
      out -= 0.16f * bump(t, 0.76f, 0.06f) * upper_back;
      out += 0.26f * bump(t, 0.58f, 0.1f) * upper_back;
      const float concha = glm::length((unit - vec2(0.28f, -0.18f)) / vec2(0.42f, 0.36f));
      out -= 0.75f * std::max(0.0f, 1.0f - concha * concha) * (1.0f - lobe);
      out += 0.32f * std::exp(-glm::dot(unit - vec2(0.78f, -0.12f), unit - vec2(0.78f, -0.12f)) / 0.02f);
      out += 0.12f * lobe * smoothstep(0.3f, 0.7f, t) * (1.0f - smoothstep(0.9f, 1.0f, t));  // the lobe's flesh
      // Leaning back: the long axis tips its top toward the back of the head.
      const float z = a * std::cos(lean) - b * std::sin(lean), y = a * std::sin(lean) + b * std::cos(lean);
      const vec3 at(0.0f, kEarRoot.y + y, kEarRoot.z + z);
      // Off the head's side where it is (the skull narrows behind the ear, the jaw is in front).
      const float side_x = body_surface(at, vec3(sx, 0.0f, 0.0f)).x;
      Point p;
      p.position = vec3(side_x + sx * std::max(out, -0.15f), at.y, at.z);
      p.uv = vec2(0.5f, 0.15f);  // plain skin
      ids.push_back(r == 0 && k > 0 ? ids.front() : asset_.add_point(p));
    }
    ids.push_back(ids.front());
    grid.push_back(ids);
  }
  ensure_surface("ears", {"ears", kSkinColor * vec3(1.0f, 0.95f, 0.95f), "", true, 0.2f, 0.6f, true});
  add_grid(asset_.surface("ears"), asset_, grid, [&](size_t, size_t) { return vec3(sx, 0.0f, 0.0f); });
}

}  // namespace face_asset
