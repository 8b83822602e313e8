// The eyes (eyeballs, lids, sockets) and the eyebrows.
#include "face_builder.hpp"

#include <algorithm>

namespace face_asset {

std::vector<uint32_t> FaceBuilder::eye_loop(int side) const {
  std::vector<uint32_t> loop = lm_.upper_lid[size_t(side)];
  const auto& lower = lm_.lower_lid[size_t(side)];
  for (size_t i = lower.size() - 2; i >= 1; --i) loop.push_back(lower[i]);
  return loop;
}

void FaceBuilder::add_eye(int side) {
  const std::vector<uint32_t> loop = eye_loop(side);
  // Centre: the opening's centroid in x and y; as far forward as the clearance allows.
  vec3 centroid(0.0f);
  for (uint32_t v : loop) centroid += point(v);
  centroid /= float(loop.size());
  float lo = centroid.z - 3.0f, hi = centroid.z;
  for (int i = 0; i < 40; ++i) {
    const float z = 0.5f * (lo + hi);
    float nearest = INFINITY;
    for (uint32_t v : loop) nearest = std::min(nearest, glm::distance(point(v), vec3(centroid.x, centroid.y, z)));
    (nearest >= kLidRadius + kOpeningClearance ? lo : hi) = z;
  }
  const vec3 center(centroid.x, centroid.y, lo);
  eye_center_[size_t(side)] = center;
  const int joint = side == 0 ? kEyeRight : kEyeLeft;

  add_eyeball(center, joint);
  add_eyelid(side, center);
  add_socket(side, center, loop);
}

void FaceBuilder::add_eyeball(vec3 center, int joint) {
  constexpr int kSegments = 40;
  // Polar angles (radians from the front pole) of each ring.
  const std::vector<float> pupil_rings = {0.0f, 0.07f, kPupilAngle};
  const std::vector<float> iris_rings = {kPupilAngle, 0.24f, 0.34f, kIrisAngle};
  std::vector<float> sclera_rings = {kIrisAngle, 0.55f};
  for (int r = 1; r <= 10; ++r) sclera_rings.push_back(0.55f + (kPi - 0.55f) * float(r) / 10.0f);

  auto make_point = [&](float polar, float azimuth) {
    Point p;
    const vec3 d(std::sin(polar) * std::cos(azimuth), std::sin(polar) * std::sin(azimuth), std::cos(polar));
    p.position = center + kEyeRadius * d;
    // Planar front projection: the eye texture is a disc (iris, pupil) on white.
    p.uv = vec2(0.5f + 0.5f * d.x, 0.5f - 0.5f * d.y);
    p.rigid_joint = joint;
    return asset_.add_point(p);
  };
  std::map<float, std::vector<uint32_t>> ring_points;
  auto ring = [&](float polar) -> const std::vector<uint32_t>& {
    auto found = ring_points.find(polar);
    if (found != ring_points.end()) return found->second;
    std::vector<uint32_t> ids;
    if (polar == 0.0f || polar >= kPi - 1e-4f) {
      ids.assign(kSegments + 1, make_point(polar, 0.0f));
    } else {
      for (int s = 0; s < kSegments; ++s) ids.push_back(make_point(polar, 2.0f * kPi * float(s) / kSegments));
      ids.push_back(ids.front());
    }
    return ring_points[polar] = ids;
  };
  auto add_band = [&](const std::string& surface, const std::vector<float>& rings) {
    std::vector<std::vector<uint32_t>> grid;
    for (float polar : rings) grid.push_back(ring(polar));
    SurfaceBuild& s = asset_.surface(surface);
    for (size_t r = 0; r + 1 < grid.size(); ++r)
      for (size_t c = 0; c + 1 < grid[r].size(); ++c) {
        const uint32_t a = grid[r][c], b = grid[r][c + 1], d = grid[r + 1][c], e = grid[r + 1][c + 1];
        const vec3 mid = 0.25f * (asset_.points[a].position + asset_.points[b].position + asset_.points[d].position +
                                  asset_.points[e].position);
        const vec3 out = mid - center;
        if (a != b) add_triangle(s, asset_, a, b, e, out);
        if (d != e) add_triangle(s, asset_, a, e, d, out);
      }
  };
  ensure_surface("pupils", {"pupils", vec3(0.02f), "eye.png", false, 1.0f, 0.1f});
  ensure_surface("irises", {"irises", kIrisColor, "eye.png", false, 1.0f, 0.15f});
  ensure_surface("sclera", {"sclera", vec3(0.93f, 0.92f, 0.9f), "eye.png", false, 1.0f, 0.15f});
  add_band("pupils", pupil_rings);
  add_band("irises", iris_rings);
  add_band("sclera", sclera_rings);

  // Pupil size: the pupil edge ring and the ring inside it slide along the sphere.
  asset_.target("pupil_dilate");
  asset_.target("pupil_constrict");
  for (float polar : {0.07f, kPupilAngle}) {
    const auto& ids = ring_points[polar];
    for (int s = 0; s < kSegments; ++s) {
      const float azimuth = 2.0f * kPi * float(s) / kSegments;
      auto at = [&](float p) {
        return center +
               kEyeRadius * vec3(std::sin(p) * std::cos(azimuth), std::sin(p) * std::sin(azimuth), std::cos(p));
      };
      const uint32_t id = ids[size_t(s)];
      asset_.target("pupil_dilate").delta[id] = at(polar * kPupilDilatedScale) - asset_.points[id].position;
      asset_.target("pupil_constrict").delta[id] = at(polar * kPupilConstrictedScale) - asset_.points[id].position;
    }
  }
}

void FaceBuilder::add_eyelid(int side, vec3 center) {
  const auto& upper = lm_.upper_lid[size_t(side)];
  const auto& lower = lm_.lower_lid[size_t(side)];
  // Columns: one beyond each corner, then the contour's columns.
  std::vector<Spherical> open_margin, closed_margin;
  auto direction = [&](uint32_t v) { return to_spherical(point(v) - center); };
  for (size_t i = 0; i < upper.size(); ++i) {
    open_margin.push_back(direction(upper[i]));
    Spherical closed = direction(lower[i]);
    closed.elevation -= kLidOvershoot;
    closed_margin.push_back(closed);
  }
  // Corner columns are shared by both contours; extend one column past each corner.
  auto extend = [&](size_t corner, size_t inward) {
    Spherical s = open_margin[corner];
    s.azimuth += (open_margin[corner].azimuth - open_margin[inward].azimuth) > 0 ? 0.14f : -0.14f;
    return s;
  };
  const Spherical first = extend(0, 1), last = extend(upper.size() - 1, upper.size() - 2);
  open_margin.insert(open_margin.begin(), first);
  open_margin.push_back(last);
  Spherical first_closed = first, last_closed = last;
  first_closed.elevation -= kLidOvershoot;
  last_closed.elevation -= kLidOvershoot;
  closed_margin.insert(closed_margin.begin(), first_closed);
  closed_margin.push_back(last_closed);

  const size_t columns = open_margin.size();
  auto lid_point = [&](size_t column, int row, float closure) {
    const Spherical open = open_margin[column];
    const Spherical root{open.azimuth, open.elevation + kLidRootAbove};
    const Spherical margin{glm::mix(open.azimuth, closed_margin[column].azimuth, closure),
                           glm::mix(open.elevation, closed_margin[column].elevation, closure)};
    const float t = float(row) / float(kLidRows);
    const Spherical s{glm::mix(root.azimuth, margin.azimuth, t), glm::mix(root.elevation, margin.elevation, t)};
    return center + kLidRadius * from_spherical(s);
  };
  std::vector<std::vector<uint32_t>> grid(kLidRows + 1);
  for (int row = 0; row <= kLidRows; ++row)
    for (size_t column = 0; column < columns; ++column) {
      Point p;
      p.position = lid_point(column, row, 0.0f);
      p.uv = vec2(0.5f, 0.15f);  // plain skin in skin.png (forehead centre)
      grid[size_t(row)].push_back(asset_.add_point(p));
    }
  ensure_surface("eyelids", {"eyelids", kSkinColor * vec3(0.88f, 0.83f, 0.82f), "", true, 0.3f, 0.5f});
  add_grid(asset_.surface("eyelids"), asset_, grid,
           [&](size_t r, size_t c) { return asset_.points[grid[r][c]].position - center; });
  // The lid's margin: its thickness, a strip from the shell's edge in toward the eyeball and a
  // little below it, facing down. Open, it is the thin line under the skin's edge; closing, it
  // is the edge the closed lid shows.
  auto margin_point = [&](size_t column, float closure) {
    const vec3 edge = lid_point(column, kLidRows, closure), above = lid_point(column, kLidRows - 1, closure);
    const vec3 out = glm::normalize(edge - center);
    // Down the lid, square to its edge (at the corners the edge itself runs steeply down, and a
    // drop along it would make slivers that turn over as the lid closes).
    const vec3 along = lid_point(std::min(column + 1, columns - 1), kLidRows, closure) -
                       lid_point(column > 0 ? column - 1 : 0, kLidRows, closure);
    vec3 down = edge - above;
    down -= glm::dot(down, out) * out;
    down -= glm::dot(down, along) / glm::dot(along, along) * along;
    return center + (kEyeRadius + kMarginClearance) * glm::normalize(out + kMarginDrop * glm::normalize(down));
  };
  std::vector<uint32_t> margin_row;
  for (size_t column = 0; column < columns; ++column) {
    Point p;
    p.position = margin_point(column, 0.0f);
    p.uv = vec2(0.5f, 0.15f);
    margin_row.push_back(asset_.add_point(p));
  }
  ensure_surface("lid_margins", {"lid_margins", kSkinColor * vec3(0.93f, 0.76f, 0.74f), "", true, 0.9f, 0.25f});
  // Between the contour's own columns only: past the corners the lid is under the skin, and the
  // columns there turn so sharply as it closes that a strip would twist through itself.
  const std::vector<uint32_t> edge_inner(grid.back().begin() + 1, grid.back().end() - 1),
      margin_inner(margin_row.begin() + 1, margin_row.end() - 1);
  add_grid(asset_.surface("lid_margins"), asset_, {edge_inner, margin_inner}, [&](size_t, size_t c) {
    return glm::normalize(asset_.points[edge_inner[c]].position - asset_.points[grid[kLidRows - 1][c + 1]].position);
  });

  // The upper lashes: a dark fringe from the margin's front edge, out and curling up, longest
  // toward the outer corner and short at both. Dense at the root (a band), then one spike per
  // lash, so that the fringe's outline is a row of lashes rather than a ribbon.
  const float outer_end = std::abs(point(upper.back()).x) > std::abs(point(upper.front()).x) ? 1.0f : 0.0f;
  const size_t lashes = (columns - 1) * size_t(kLashesPerSpan);
  auto lash = [&](size_t k, float closure) {
    // Where along the margin (0..1) and the frame there: out from the eye, up the lid.
    const float along = float(k) / float(lashes);
    const float f = along * float(columns - 1);
    const size_t c = std::min(size_t(f), columns - 2);
    const float w = f - float(c);
    const vec3 edge = glm::mix(lid_point(c, kLidRows, closure), lid_point(c + 1, kLidRows, closure), w);
    const vec3 above = glm::mix(lid_point(c, kLidRows - 1, closure), lid_point(c + 1, kLidRows - 1, closure), w);
    const vec3 out = glm::normalize(edge - center);
    const vec3 up = glm::normalize((above - edge) - glm::dot(above - edge, out) * out);
    const float from_outer = std::abs(along - outer_end);  // 0 at the outer corner
    const float length = kLashLength * (0.55f + 0.45f * std::sqrt(std::max(0.0f, std::sin(kPi * along)))) *
                         (1.1f - 0.35f * from_outer) *
                         (k % 3 == 0   ? 1.0f
                          : k % 3 == 1 ? 0.78f
                                       : 0.88f);
    // Out from the margin a little downward, clear of the skin over the open lid, then curling up.
    const vec3 root = center + (kLidRadius + 0.01f) * out;
    const vec3 middle = root + 0.3f * length * glm::normalize(out - 0.25f * up);
    const vec3 tip = middle + 0.7f * length * glm::normalize(out + 0.55f * up);
    return std::array<vec3, 3>{root, middle, tip};
  };
  ensure_surface("eyelashes", {"eyelashes", kLashColor, "", false, 0.15f, 0.7f, true});
  SurfaceBuild& lash_surface = asset_.surface("eyelashes");
  std::vector<std::array<uint32_t, 3>> lash_ids;
  for (size_t k = 0; k <= lashes; ++k) {
    const auto at = lash(k, 0.0f);
    std::array<uint32_t, 3> ids{};
    for (size_t j = 0; j < 3; ++j) {
      Point p;
      p.position = at[j];
      p.uv = vec2(float(k) / float(lashes), float(j) / 2.0f);
      ids[j] = asset_.add_point(p);
    }
    lash_ids.push_back(ids);
  }
  for (size_t k = 0; k < lashes; ++k) {
    const vec3 out = glm::normalize(asset_.points[lash_ids[k][0]].position - center);
    add_triangle(lash_surface, asset_, lash_ids[k][0], lash_ids[k + 1][0], lash_ids[k + 1][1], out);
    add_triangle(lash_surface, asset_, lash_ids[k][0], lash_ids[k + 1][1], lash_ids[k][1], out);
    add_triangle(lash_surface, asset_, lash_ids[k][1], lash_ids[k + 1][1], lash_ids[k][2], out);
  }

  // The lower lashes: shorter and sparser, from the lower lid's edge (the mask's contour), out
  // and down. They are embedded in the skin beside their root, so they follow every morph that
  // moves the lower lid.
  {
    const size_t spans = lower.size() - 1, per_span = size_t(kLashesPerSpan) / 2;
    const size_t count = spans * per_span;
    std::vector<std::array<uint32_t, 3>> ids;
    for (size_t k = 0; k <= count; ++k) {
      const float along = float(k) / float(count);
      const float f = along * float(spans);
      const size_t c = std::min(size_t(f), spans - 1);
      const vec3 edge = glm::mix(point(lower[c]), point(lower[c + 1]), f - float(c));
      const vec3 out = glm::normalize(edge - center);
      const vec3 down(0.0f, -1.0f, 0.0f);
      const float length =
          kLowerLashLength * std::sqrt(std::max(0.0f, std::sin(kPi * along))) * (k % 2 == 0 ? 1.0f : 0.75f);
      const vec3 root = edge + 0.02f * out;
      const vec3 middle = root + 0.4f * length * glm::normalize(out + 0.3f * down);
      const vec3 tip = middle + 0.6f * length * glm::normalize(out + 1.0f * down);
      const Embedding e = embed(asset_, mask_triangles_, edge);
      std::array<uint32_t, 3> lash{};
      const vec3 at[3] = {root, middle, tip};
      for (size_t j = 0; j < 3; ++j) {
        Point p;
        p.position = at[j];
        p.uv = vec2(along, float(j) / 2.0f);
        lash[j] = asset_.add_point(p);
        embedded_.push_back({lash[j], e});
      }
      ids.push_back(lash);
    }
    // Spikes alone, no band at the root: the lower lashes are finer than the upper.
    for (size_t k = 0; k < count; ++k) {
      const vec3 out = glm::normalize(asset_.points[ids[k][0]].position - center);
      add_triangle(lash_surface, asset_, ids[k][0], ids[k + 1][0], ids[k][1], out);
      add_triangle(lash_surface, asset_, ids[k][1], ids[k + 1][0], ids[k][2], out);
    }
  }

  for (int k = 1; k <= kLidInbetweens; ++k) {
    const float closure = float(k) / float(kLidInbetweens);
    Target& target = asset_.target("eyelid_close_" + std::to_string(k));
    for (int row = 0; row <= kLidRows; ++row)
      for (size_t column = 0; column < columns; ++column) {
        const uint32_t id = grid[size_t(row)][column];
        target.delta[id] = lid_point(column, row, closure) - asset_.points[id].position;
      }
    for (size_t column = 0; column < columns; ++column)
      target.delta[margin_row[column]] = margin_point(column, closure) - asset_.points[margin_row[column]].position;
    for (size_t l = 0; l <= lashes; ++l) {
      const auto at = lash(l, closure);
      for (size_t j = 0; j < 3; ++j) target.delta[lash_ids[l][j]] = at[j] - asset_.points[lash_ids[l][j]].position;
    }
  }
}

void FaceBuilder::add_socket(int side, vec3 center, const std::vector<uint32_t>& loop) {
  std::vector<uint32_t> outer = loop, inner;
  for (uint32_t v : loop) {
    Point p;
    p.position = center + kSocketRadius * glm::normalize(point(v) - center);
    p.uv = asset_.points[v].uv;
    inner.push_back(asset_.add_point(p));
  }
  outer.push_back(outer.front());
  inner.push_back(inner.front());
  ensure_surface("eye_sockets", {"eye_sockets", kSkinColor * vec3(0.86f, 0.72f, 0.7f), "", true, 0.3f, 0.5f});
  add_grid(asset_.surface("eye_sockets"), asset_, {outer, inner}, [&](size_t, size_t) { return vec3(0, 0, 1); });
  socket_inner_[size_t(side)] = inner;
}

void FaceBuilder::add_eyebrows() {
  ensure_surface("eyebrows", {"eyebrows", kBrowColor, "", false, 0.1f, 0.8f});
  for (int side = 0; side < 2; ++side) {
    const auto& up = lm_.brow_upper[size_t(side)];
    const auto& low = lm_.brow_lower[size_t(side)];
    auto curve = [&](const std::vector<uint32_t>& ids, float t) {
      // Catmull-Rom through the landmark points, t in [0, 1].
      const float f = t * float(ids.size() - 1);
      const int i = std::min(int(f), int(ids.size()) - 2);
      const float u = f - float(i);
      auto at = [&](int k) { return point(ids[size_t(std::clamp(k, 0, int(ids.size()) - 1))]); };
      const vec3 p0 = at(i - 1), p1 = at(i), p2 = at(i + 1), p3 = at(i + 2);
      return 0.5f * ((2.0f * p1) + (-p0 + p2) * u + (2.0f * p0 - 5.0f * p1 + 4.0f * p2 - p3) * u * u +
                     (-p0 + 3.0f * p1 - 3.0f * p2 + p3) * u * u * u);
    };
    constexpr int kColumns = 14, kRows = 3;
    std::vector<std::vector<uint32_t>> grid(kRows + 1);
    for (int r = 0; r <= kRows; ++r)
      for (int c = 0; c <= kColumns; ++c) {
        const float t = float(c) / kColumns;
        // Taper the tail (outer end, t = 0) and round the head.
        const float taper = 1.0f - 0.55f * (1.0f - smoothstep(0.0f, 0.45f, t));
        const vec3 bottom = curve(low, t), top = curve(up, t);
        const vec3 middle = 0.5f * (bottom + top);
        const float s = (float(r) / kRows - 0.5f) * taper;
        vec3 p = middle + s * (top - bottom);
        const Embedding e = embed(asset_, mask_triangles_, p);
        const vec3 surface_point = e.barycentric.x * point(e.corners[0]) + e.barycentric.y * point(e.corners[1]) +
                                   e.barycentric.z * point(e.corners[2]);
        const vec3 normal = glm::normalize(
            glm::cross(point(e.corners[1]) - point(e.corners[0]), point(e.corners[2]) - point(e.corners[0])));
        // Raised most along the middle line, flush at the edges.
        const float lift = 0.02f + 0.07f * (1.0f - std::abs(2.0f * float(r) / kRows - 1.0f));
        Point q;
        q.position = surface_point + lift * normal;
        q.uv = vec2(t, float(r) / kRows);
        const uint32_t id = asset_.add_point(q);
        embedded_.push_back({id, e});
        grid[size_t(r)].push_back(id);
      }
    add_grid(asset_.surface("eyebrows"), asset_, grid, [&](size_t, size_t) { return vec3(0, 0.3f, 1); });
  }
}

}  // namespace face_asset
