// The mouth cavity, the teeth and the tongue.
#include "face_builder.hpp"

#include <functional>

#include <algorithm>

namespace face_asset {

std::vector<uint32_t> FaceBuilder::mouth_loop() const {
  std::vector<uint32_t> loop = lm_.inner_upper;
  for (size_t i = lm_.inner_lower.size() - 2; i >= 1; --i) loop.push_back(lm_.inner_lower[i]);
  return loop;
}

void FaceBuilder::add_mouth_cavity() {
  const std::vector<uint32_t> loop = mouth_loop();
  vec3 mouth(0.0f);
  for (uint32_t v : loop) mouth += point(v);
  mouth /= float(loop.size());
  mouth_center_ = mouth;
  const float half_width = std::abs(point(lm_.inner_upper.front()).x - mouth.x);
  struct Ring {
    float a, b, depth;
  };
  const Ring rings[] = {{2.0f, 0.95f, 0.55f}, {2.35f, 1.55f, 1.5f}, {2.1f, 1.5f, 2.9f}, {1.2f, 1.0f, 3.6f}};
  std::vector<std::vector<uint32_t>> grid{loop};
  grid[0].push_back(loop.front());
  for (size_t k = 0; k < std::size(rings); ++k) {
    std::vector<uint32_t> ids;
    for (size_t j = 0; j < loop.size(); ++j) {
      const vec3 lip = point(loop[j]);
      const bool upper = j < lm_.inner_upper.size();
      const float s = std::clamp((lip.x - mouth.x) / half_width, -1.0f, 1.0f);
      const float angle = upper ? std::acos(-s) : -std::acos(-s);
      const float x = -rings[k].a * std::cos(angle);
      Point p;
      p.position = vec3(mouth.x + x, mouth.y + rings[k].b * std::sin(angle) - 0.15f * float(k),
                        mouth.z - rings[k].depth - 0.28f * x * x);
      p.uv = vec2(0.5f);
      const bool corner = std::abs(s) > 0.999f;
      p.jaw_weight = corner ? 0.5f : (upper ? 0.0f : 1.0f);
      ids.push_back(asset_.add_point(p));
    }
    ids.push_back(ids.front());
    grid.push_back(ids);
  }
  Point back;
  back.position = vec3(mouth.x, mouth.y - 0.6f, mouth.z - 3.9f);
  back.jaw_weight = 0.5f;
  grid.push_back(std::vector<uint32_t>(grid.back().size(), asset_.add_point(back)));
  ensure_surface("mouth_cavity", {"mouth_cavity", vec3(0.28f, 0.07f, 0.08f), "", false, 0.1f, 0.7f, true});
  // Normals face into the pouch (toward the mouth's axis), where the viewer looks from.
  add_grid(asset_.surface("mouth_cavity"), asset_, grid, [&](size_t r, size_t c) {
    const vec3 p = asset_.points[grid[r][c]].position;
    return vec3(mouth.x, mouth.y - 0.3f, p.z) - p + vec3(0, 0, 0.3f);
  });
  cavity_rings_ = grid;
}

void FaceBuilder::add_teeth(bool upper) {
  const vec3 m = mouth_center_;
  const float front_z = m.z - (upper ? 0.42f : 0.58f);
  const float arch = 0.30f;  // z = front_z − arch·x²
  const float edge_y = upper ? m.y - 0.12f : m.y - 0.2f;
  const float root_y = upper ? m.y + 0.95f : m.y - 1.1f;
  const float thickness = 0.38f;
  const float half_extent = upper ? 2.55f : 2.35f;
  const std::vector<float> widths = {0.86f, 0.66f, 0.78f, 0.7f, 0.7f, 1.0f};
  // Arc length of the arch from x = 0 to x = half_extent.
  auto arch_point = [&](float x) { return vec2(x, front_z - arch * x * x); };
  std::vector<float> xs{0.0f};
  std::vector<float> lengths{0.0f};
  for (int i = 1; i <= 400; ++i) {
    const float x = half_extent * float(i) / 400.0f;
    xs.push_back(x);
    lengths.push_back(lengths.back() + glm::distance(arch_point(x), arch_point(xs[xs.size() - 2])));
  }
  float total = 0;
  for (float w : widths) total += w;
  auto x_at_length = [&](float s) {
    for (size_t i = 1; i < lengths.size(); ++i)
      if (lengths[i] >= s) return glm::mix(xs[i - 1], xs[i], (s - lengths[i - 1]) / (lengths[i] - lengths[i - 1]));
    return xs.back();
  };
  const float scale = lengths.back() / total;
  std::vector<float> boundaries{0.0f};
  for (float w : widths) boundaries.push_back(boundaries.back() + w * scale);
  const float jaw = upper ? 0.0f : 1.0f;
  auto make = [&](vec3 p, vec2 uv) {
    Point q;
    q.position = p;
    q.uv = uv;
    q.jaw_weight = jaw;
    return asset_.add_point(q);
  };
  const float direction = upper ? 1.0f : -1.0f;  // from edge toward root
  const std::string name = upper ? "upper_teeth" : "lower_teeth";
  ensure_surface(name, {name, vec3(0.93f, 0.9f, 0.82f), "teeth.png", false, 0.7f, 0.3f});
  SurfaceBuild& teeth = asset_.surface(name);
  // Where along the arch (cm from the middle, signed by side) a tooth's point lies, and its
  // frame: the arch's point, and inward (toward the tongue).
  auto frame = [&](float s) {
    const float x = (s < 0 ? -1.0f : 1.0f) * x_at_length(std::abs(s));
    const vec2 a = arch_point(x);
    const vec2 tangent = glm::normalize(vec2(1.0f, -2.0f * arch * x));
    vec2 inward(-tangent.y, tangent.x);
    if (inward.y > 0) inward = -inward;
    return std::pair{a, inward};
  };
  // Each tooth on its own: a rounded block between its boundaries on the arch, a little narrower
  // than its slot so that a dark gap shows between neighbours, its biting edge rounded at the
  // corners (a superellipse across the tooth), thinner at the edge than at the root, and closed
  // at both sides. Five columns across, five rows from the front root over the edge to the back
  // root.
  constexpr int kAcross = 6;
  constexpr float kGap = 0.035f;  // cm between neighbouring teeth
  for (int side : {-1, 1})
    for (size_t t = 0; t < widths.size(); ++t) {
      const float from = boundaries[t] + kGap * 0.5f, to = boundaries[t + 1] - kGap * 0.5f;
      std::vector<std::vector<uint32_t>> grid(5);
      for (int k = 0; k <= kAcross; ++k) {
        const float f = float(k) / kAcross;  // across the tooth
        const float s = float(side) * glm::mix(from, to, f);
        const auto [a, inward] = frame(s);
        // The edge: level across the middle, rising toward the corners.
        const float across = std::abs(2.0f * f - 1.0f);
        const float corner = 1.0f - std::sqrt(std::max(0.0f, 1.0f - std::pow(across, 4.0f)));
        const float edge = edge_y + direction * 0.12f * corner;
        // The front face bulges a little across the tooth (labial convexity).
        const float bulge = 0.05f * (1.0f - across * across);
        const vec3 front_root(a.x - inward.x * bulge, root_y, a.y - inward.y * bulge);
        const vec3 front_edge(a.x - inward.x * bulge * 0.5f, edge, a.y - inward.y * bulge * 0.5f);
        const vec3 tip(a.x + inward.x * thickness * 0.25f, edge - direction * 0.02f,
                       a.y + inward.y * thickness * 0.25f);
        const vec3 back_edge(a.x + inward.x * thickness * 0.7f, edge + direction * 0.12f,
                             a.y + inward.y * thickness * 0.7f);
        const vec3 back_root(a.x + inward.x * thickness, root_y, a.y + inward.y * thickness);
        const float u = 0.5f + 0.5f * s / lengths.back();
        grid[0].push_back(make(front_root, vec2(u, upper ? 0.0f : 1.0f)));
        grid[1].push_back(make(front_edge, vec2(u, upper ? 0.9f : 0.1f)));
        grid[2].push_back(make(tip, vec2(u, upper ? 0.97f : 0.03f)));
        grid[3].push_back(make(back_edge, vec2(u, upper ? 0.9f : 0.1f)));
        grid[4].push_back(make(back_root, vec2(u, upper ? 0.0f : 1.0f)));
      }
      const vec3 centre(0.0f, m.y, front_z - 2.0f);
      add_grid(teeth, asset_, grid, [&](size_t r, size_t c) {
        const vec3 p = asset_.points[grid[r][c]].position;
        vec3 out = p - vec3(centre.x, p.y, centre.z);
        if (r >= 2) out = -out;  // the back face looks inward
        if (r == 1 || r == 2) out += vec3(0, -direction * 0.5f, 0);
        return out;
      });
      // The sides: a fan from the side's middle (between the edge and the root) to its rim.
      for (const size_t c : {size_t(0), size_t(kAcross)}) {
        const vec3 sideways = glm::normalize(asset_.points[grid[0][c]].position -
                                             asset_.points[grid[0][c == 0 ? 1 : kAcross - 1]].position);
        vec3 middle(0.0f);
        for (size_t r = 0; r < grid.size(); ++r) middle += asset_.points[grid[r][c]].position;
        const uint32_t hub = make(middle / float(grid.size()), asset_.points[grid[1][c]].uv);
        for (size_t r = 0; r + 1 < grid.size(); ++r)
          add_triangle(teeth, asset_, hub, grid[r][c], grid[r + 1][c], sideways);
        add_triangle(teeth, asset_, hub, grid.back()[c], grid.front()[c], sideways);
      }
    }
  add_gums(
      upper, [&](float s) { return frame(s); }, lengths.back(), boundaries, root_y, thickness, jaw);
}

void FaceBuilder::add_gums(bool upper, const std::function<std::pair<vec2, vec2>(float)>& frame, float length,
                           const std::vector<float>& boundaries, float root_y, float thickness, float jaw) {
  // The gums: a band over the roots along the arch, in front of and behind the teeth, its edge
  // scalloped (down between the teeth, the papillae, up over each tooth's middle).
  const float direction = upper ? 1.0f : -1.0f;  // toward the root
  constexpr int kPerTooth = 6;
  std::vector<float> along;  // signed cm along the arch
  for (int side : {-1, 1}) {
    std::vector<float> half;
    for (size_t t = 0; t + 1 < boundaries.size(); ++t)
      for (int k = 0; k < kPerTooth; ++k)
        half.push_back(float(side) * glm::mix(boundaries[t], boundaries[t + 1], float(k) / kPerTooth));
    half.push_back(float(side) * (boundaries.back() + 0.15f));
    if (side < 0) {
      std::reverse(half.begin(), half.end());
      half.pop_back();  // the middle comes from the other side
    }
    along.insert(along.end(), half.begin(), half.end());
  }
  auto make = [&](vec3 p) {
    Point q;
    q.position = p;
    q.uv = vec2(0.5f, 0.5f);
    q.jaw_weight = jaw;
    return asset_.add_point(q);
  };
  std::vector<std::vector<uint32_t>> grid(4);
  for (float s : along) {
    const auto [a, inward] = frame(std::clamp(s, -length, length));
    // How far the gum line comes down the tooth here: most between teeth.
    float nearest = INFINITY;
    for (float b : boundaries) nearest = std::min(nearest, std::abs(std::abs(s) - b));
    const float papilla = 1.0f - smoothstep(0.0f, 0.22f, nearest);
    const float line = root_y - direction * (0.18f + 0.14f * papilla);
    const float top = root_y + direction * 0.25f;
    const vec2 front = a - inward * 0.07f, back = a + inward * (thickness + 0.07f);
    grid[0].push_back(make(vec3(front.x, top, front.y)));
    grid[1].push_back(make(vec3(front.x, line, front.y)));
    grid[2].push_back(make(vec3(back.x, line, back.y)));
    grid[3].push_back(make(vec3(back.x, top, back.y)));
  }
  ensure_surface("gums", {"gums", vec3(0.78f, 0.42f, 0.44f), "", false, 0.5f, 0.4f});
  SurfaceBuild& gums = asset_.surface("gums");
  const vec3 centre(0.0f, root_y, frame(0.0f).first.y - 2.0f);
  add_grid(gums, asset_, grid, [&](size_t r, size_t c) {
    const vec3 p = asset_.points[grid[r][c]].position;
    vec3 out = p - vec3(centre.x, p.y, centre.z);
    if (r == 2) out = -out;
    if (r == 1) out = vec3(0, -direction, 0);
    return out;
  });
}

void FaceBuilder::add_tongue() {
  const vec3 m = mouth_center_;
  // Sized to lie inside the mouth cavity's pouch (add_mouth_cavity) in every mouth shape.
  const vec3 center(m.x, m.y - 0.85f, m.z - 2.4f);
  const vec3 radii(1.5f, 0.42f, 1.35f);
  tongue_center_ = center;
  tongue_radii_ = radii;
  constexpr int kRings = 8, kSegments = 24;
  std::vector<std::vector<uint32_t>> grid;
  for (int r = 0; r <= kRings; ++r) {
    const float polar = 0.5f * kPi * float(r) / kRings;  // 0: top of the dome, π/2: its rim
    std::vector<uint32_t> ids;
    for (int s = 0; s < kSegments; ++s) {
      const float azimuth = 2.0f * kPi * float(s) / kSegments;
      const vec3 d(std::sin(polar) * std::cos(azimuth), std::cos(polar), std::sin(polar) * std::sin(azimuth));
      Point p;
      p.position = center + radii * d;
      p.position.y -= 0.12f * (p.position.z - center.z) / radii.z;  // tip slightly lower
      p.uv = vec2(0.5f + 0.5f * d.x, 0.5f + 0.5f * d.z);
      // The root of the tongue turns less with the jaw than its tip, as the pouch's back does.
      p.jaw_weight = 1.0f - 0.45f * smoothstep(0.0f, 1.0f, (center.z - p.position.z) / radii.z);
      if (r == 0 && s > 0) {
        ids.push_back(ids.front());
      } else {
        ids.push_back(asset_.add_point(p));
        tongue_points_.push_back(ids.back());
      }
    }
    ids.push_back(ids.front());
    grid.push_back(ids);
  }
  ensure_surface("tongue", {"tongue", vec3(0.72f, 0.32f, 0.33f), "", false, 0.5f, 0.4f});
  add_grid(asset_.surface("tongue"), asset_, grid,
           [&](size_t r, size_t c) { return asset_.points[grid[r][c]].position - center; });
}

}  // namespace face_asset
