// The rig: jaw weights, the morph targets and the rig table written to extras.mien.
#include "face_builder.hpp"

#include <algorithm>

namespace face_asset {

void FaceBuilder::compute_jaw_weights() {
  const float corner_x = std::abs(point(lm_.inner_upper.front()).x);
  const float corner_y = point(lm_.inner_upper.front()).y;
  std::vector<float> weight(asset_.points.size(), 0.0f);
  std::vector<bool> pinned(asset_.points.size(), false);
  // Lips: the upper lip stays, the lower follows the jaw, and both blend to one half at the
  // mouth corners so the corner triangles stretch instead of folding over.
  const vec3 inner_corners[2] = {point(lm_.inner_upper.front()), point(lm_.inner_upper.back())};
  auto corner_blend = [&](uint32_t v) {
    const float d = std::min(glm::distance(point(v), inner_corners[0]), glm::distance(point(v), inner_corners[1]));
    return 0.5f * gaussian(d, kLipCornerBlend);
  };
  for (uint32_t v : upper_lip_points_) {
    weight[v] = corner_blend(v);
    pinned[v] = true;
  }
  for (uint32_t v : lower_lip_points_) {
    weight[v] = upper_lip_points_.count(v) ? 0.5f : 1.0f - corner_blend(v);
    pinned[v] = true;
  }
  for (uint32_t v :
       {lm_.inner_upper.front(), lm_.inner_upper.back(), lm_.outer_upper.front(), lm_.outer_upper.back()}) {
    weight[v] = 0.5f;
    pinned[v] = true;
  }
  for (uint32_t v = 0; v < mesh_.positions.size(); ++v) {
    if (pinned[v]) continue;
    const vec3 p = point(v);
    const float ax = std::abs(p.x);
    // The top of the jaw region: the mouth line in front, rising toward the hinge at the side.
    const float top = ax <= corner_x ? corner_y : corner_y + (ax - corner_x) * 0.32f;
    weight[v] = smoothstep(top + 0.2f, top - 1.4f, p.y);
  }
  std::vector<std::vector<uint32_t>> neighbours(asset_.points.size());
  for (const auto& t : mask_triangles_)
    for (int k = 0; k < 3; ++k) {
      neighbours[t[size_t(k)]].push_back(t[size_t((k + 1) % 3)]);
      neighbours[t[size_t((k + 1) % 3)]].push_back(t[size_t(k)]);
    }
  for (int iteration = 0; iteration < 4; ++iteration) {
    std::vector<float> next = weight;
    for (uint32_t v = 0; v < mesh_.positions.size(); ++v) {
      if (pinned[v] || neighbours[v].empty()) continue;
      float sum = 0;
      for (uint32_t n : neighbours[v]) sum += weight[n];
      next[v] = 0.5f * weight[v] + 0.5f * sum / float(neighbours[v].size());
    }
    weight = next;
  }
  // Weights within kWeightSnap of 0 or 1 are snapped there, so rigid parts are exactly rigid.
  for (uint32_t v = 0; v < mesh_.positions.size(); ++v) {
    float w = weight[v];
    if (w < kWeightSnap) w = 0.0f;
    if (w > 1.0f - kWeightSnap) w = 1.0f;
    asset_.points[v].jaw_weight = w;
  }
}

void FaceBuilder::add_mask_morphs() {
  const auto n = mesh_.positions.size();
  const vec3 corner_r = point(lm_.outer_upper.front()), corner_l = point(lm_.outer_upper.back());
  const vec3 corners[2] = {corner_r, corner_l};
  auto lip_amount = [&](uint32_t v) {
    return (upper_lip_points_.count(v) || lower_lip_points_.count(v))
               ? 1.0f
               : gaussian(glm::distance(point(v), mouth_center_), 1.6f) * 0.6f;
  };
  // Eye guard: brow motion fades out toward the upper lid contour so the opening keeps its shape.
  auto above_eye = [&](vec3 p, int side) {
    const vec3 e = eye_center_[size_t(side)];
    const float top = e.y + 0.45f;
    return smoothstep(top, top + 0.9f, p.y) * (1.0f - smoothstep(2.5f, 3.5f, std::abs(p.x - e.x)));
  };
  auto brow_amount = [&](vec3 p, int side) {
    const auto& up = lm_.brow_upper[size_t(side)];
    const auto& low = lm_.brow_lower[size_t(side)];
    float d = INFINITY;
    for (size_t i = 0; i < up.size(); ++i) d = std::min(d, glm::distance(p, 0.5f * (point(up[i]) + point(low[i]))));
    const float forehead = p.y > point(up[2]).y ? 0.35f * smoothstep(9.0f, 5.0f, p.y) : 0.0f;
    return std::max(gaussian(d, 1.1f), forehead) * above_eye(p, side);
  };
  auto inner_brow = [&](vec3 p, int side) {
    const vec3 inner = 0.5f * (point(lm_.brow_upper[size_t(side)].back()) + point(lm_.brow_lower[size_t(side)].back()));
    return gaussian(glm::distance(p, inner), 1.3f) * above_eye(p, side);
  };
  auto side_of = [](vec3 p) { return p.x < 0.0f ? 0 : 1; };

  // Create every target first: target() may grow the vector, which would move earlier ones.
  for (const char* name : {"mouth_wide", "mouth_pucker", "smile", "frown", "upper_lip_raise", "brow_up", "brow_down",
                           "brow_inner_up", "brow_inner_down", "brow_squeeze"})
    asset_.target(name);
  Target* mouth_wide = &asset_.target("mouth_wide");
  Target* pucker = &asset_.target("mouth_pucker");
  Target* smile = &asset_.target("smile");
  Target* frown = &asset_.target("frown");
  Target* upper_lip = &asset_.target("upper_lip_raise");
  Target* brow_up = &asset_.target("brow_up");
  Target* brow_down = &asset_.target("brow_down");
  Target* inner_up = &asset_.target("brow_inner_up");
  Target* inner_down = &asset_.target("brow_inner_down");
  Target* squeeze = &asset_.target("brow_squeeze");

  for (uint32_t v = 0; v < n; ++v) {
    const vec3 p = point(v);
    // Toward-the-centre motions fade to zero at x = 0 so the midline stays on it.
    const float sx = std::clamp(p.x / 0.6f, -1.0f, 1.0f);
    for (const vec3& corner : corners) {
      const float cs = sign_of(corner.x);
      const float near = gaussian(glm::distance(p, corner), 1.5f);
      mouth_wide->delta[v] += near * vec3(0.55f * cs, 0.0f, -0.22f);
      pucker->delta[v] += gaussian(glm::distance(p, corner), 1.7f) * vec3(-0.75f * cs, 0.0f, 0.25f);
      const float smile_near = gaussian(glm::distance(p, corner), 1.5f);
      smile->delta[v] += smile_near * vec3(0.45f * cs, 0.72f, -0.36f);
      frown->delta[v] += gaussian(glm::distance(p, corner), 1.3f) * vec3(-0.1f * cs, -0.62f, -0.06f);
      // Cheeks rise with a smile.
      const vec3 cheek(corner.x + cs * 1.3f, corner.y + 2.0f, 0.0f);
      const float cheek_near =
          gaussian(glm::length(vec2(p.x - cheek.x, p.y - cheek.y)), 1.5f) * smoothstep(2.0f, 4.0f, p.z);
      smile->delta[v] += cheek_near * vec3(0.06f * cs, 0.38f, 0.22f);
    }
    const float lips = lip_amount(v);
    mouth_wide->delta[v].z += -0.12f * lips;
    pucker->delta[v].z += 0.45f * lips;
    // Upper lip raise: the upper lip and the skin just above it, strongest either side of centre.
    if (!lower_lip_points_.count(v) || upper_lip_points_.count(v)) {
      const float above = smoothstep(mouth_center_.y - 0.1f, mouth_center_.y + 0.2f, p.y);
      const float near =
          std::max(gaussian(glm::length(vec2(std::abs(p.x) - 0.9f, p.y - (mouth_center_.y + 0.6f))), 1.1f), 0.0f);
      upper_lip->delta[v] += above * near * vec3(0.0f, 0.38f, 0.08f);
    }
    const int side = side_of(p);
    const float brow = brow_amount(p, side);
    brow_up->delta[v] += brow * vec3(0.0f, 0.6f, 0.05f);
    brow_down->delta[v] += brow * vec3(-0.08f * sx, -0.38f, 0.04f);
    const float inner = inner_brow(p, side);
    inner_up->delta[v] += inner * vec3(0.05f * sx, 0.5f, 0.02f);
    inner_down->delta[v] += inner * vec3(-0.12f * sx, -0.4f, 0.08f);
    squeeze->delta[v] += inner * vec3(-0.32f * sx, -0.08f, 0.1f);
  }
  // The face oval joins the back of the head, which has no morphs: every mask morph fades
  // out toward it, so the seam never opens or folds.
  for (uint32_t v = 0; v < n; ++v) {
    float to_oval = INFINITY;
    for (uint32_t o : lm_.face_oval) to_oval = std::min(to_oval, glm::distance(point(v), point(o)));
    const float keep = smoothstep(0.2f, 2.2f, to_oval);
    for (Target* t : {mouth_wide, pucker, smile, frown, upper_lip, brow_up, brow_down, inner_up, inner_down, squeeze})
      t->delta[v] *= keep;
  }
}

void FaceBuilder::add_speech_morphs() {
  const auto n = mesh_.positions.size();
  const vec3 m = mouth_center_;
  const vec3 corner_r = point(lm_.outer_upper.front()), corner_l = point(lm_.outer_upper.back());
  const float half_width = 0.5f * std::abs(corner_l.x - corner_r.x);
  const float inner_half = std::abs(point(lm_.inner_upper.front()).x - m.x);
  for (const char* name : {"lip_round", "lip_press", "lower_lip_tuck", "tongue_up", "tongue_out"}) asset_.target(name);
  Target* round = &asset_.target("lip_round");
  Target* press = &asset_.target("lip_press");
  Target* tuck = &asset_.target("lower_lip_tuck");
  Target* tongue_up = &asset_.target("tongue_up");
  Target* tongue_out = &asset_.target("tongue_out");
  // 1 at the middle of the mouth, 0 at (and beyond) the inner corners.
  auto middle = [&](float x) {
    const float t = std::clamp((x - m.x) / inner_half, -1.0f, 1.0f);
    return 1.0f - t * t;
  };
  // Height above (+) or below (−) the line where the lips meet, and how far a vermilion point
  // lies from that line relative to the lip's thickness there (0 on the line, 1 at the edge).
  auto lip_depth = [&](vec3 p) {
    const float h = p.y - lip_midline_y(p.x);
    return std::clamp(std::abs(h) / 0.75f, 0.0f, 1.0f);
  };
  for (uint32_t v = 0; v < n; ++v) {
    const vec3 p = point(v);
    const bool upper = upper_lip_points_.count(v) > 0, lower = lower_lip_points_.count(v) > 0;
    const float lips = (upper || lower) ? 1.0f : gaussian(glm::distance(p, m), 1.4f) * 0.7f;
    const float mid = middle(p.x);
    const float sx = std::clamp((p.x - m.x) / half_width, -1.5f, 1.5f);
    // Rounding: corners drawn in, lips pushed forward, and a small round opening at the middle.
    {
      vec3 d(0.0f);
      for (const vec3& corner : {corner_r, corner_l}) {
        const float cs = sign_of(corner.x);
        d += gaussian(glm::distance(p, corner), 1.6f) * vec3(-0.62f * cs, 0.0f, 0.3f);
      }
      d.z += 0.62f * lips;
      const float open = 0.2f * mid * (1.0f - 0.6f * lip_depth(p));
      if (upper && !lower) d.y += open;
      if (lower && !upper) d.y -= open;
      d.x -= 0.05f * sx * lips;
      round->delta[v] = d;
    }
    // Press: the lips thin toward the line where they meet and draw back a little.
    if (upper != lower) {
      const float h = p.y - lip_midline_y(p.x);
      press->delta[v] = vec3(0.0f, -0.42f * h * (0.4f + 0.6f * mid), -0.16f * (0.5f + 0.5f * mid));
    } else {
      press->delta[v] = vec3(0.0f, 0.0f, -0.08f * lips);
    }
    // Tuck: the lower lip rolls up and back until its inner edge rests on the upper teeth's
    // biting edge (1 cm behind where the lips meet); the upper lip lifts to show them.
    if (lower && !upper) {
      const float depth = lip_depth(p);
      tuck->delta[v] = mid * vec3(0.0f, -0.04f + 0.26f * depth, -0.86f + 0.62f * depth);
    } else if (upper && !lower) {
      tuck->delta[v] = mid * vec3(0.0f, 0.34f * (1.0f - 0.55f * lip_depth(p)), -0.05f);
    } else if (!upper && !lower && p.y < m.y) {
      // The skin below the lower lip follows its roll.
      tuck->delta[v] = gaussian(glm::distance(p, m + vec3(0, -1.1f, 0.5f)), 0.9f) * vec3(0.0f, 0.16f, -0.18f);
    }
  }
  // The tongue: its front half moves, most at the tip, so the sides stay behind the teeth.
  const vec3 c = tongue_center_, r = tongue_radii_;
  for (uint32_t v : tongue_points_) {
    const vec3 p = point(v);
    const float front = std::clamp((p.z - c.z) / r.z, 0.0f, 1.0f);
    const float w = smoothstep(0.15f, 1.0f, front);
    const float x = (p.x - c.x) / r.x;
    // Up: the tip rises to the ridge behind the upper incisors and curls back a little.
    const float rise = std::pow(smoothstep(-0.4f, 1.0f, front), 1.5f);
    tongue_up->delta[v] = rise * vec3(-0.2f * x, 1.75f, -0.2f);
    // Out: the tip narrows and slides forward between the incisors; the sides, beside the
    // lower teeth, stay where they are.
    const float narrow = 1.0f - smoothstep(0.2f, 0.65f, std::abs(x));
    // The tip flattens as it goes: its underside (the dome's rim) rises more than its top.
    const float height = std::clamp((p.y - c.y) / r.y, 0.0f, 1.0f);
    // The lift reaches further back than the slide, so the underside clears the lower incisors.
    const float lift = smoothstep(-0.2f, 0.7f, (p.z - c.z) / r.z) * (1.0f - smoothstep(0.35f, 0.9f, std::abs(x)));
    tongue_out->delta[v] =
        vec3(-0.7f * w * w * (p.x - c.x), lift * (0.75f + 0.8f * (1.0f - height)), 0.9f * w * w * narrow);
  }
}

void FaceBuilder::derive_embedded_morphs() {
  for (Target& target : asset_.targets) target.delta.resize(asset_.points.size(), vec3(0.0f));
  for (const auto& e : embedded_) {
    for (Target& target : asset_.targets) {
      vec3 d(0.0f);
      for (int k = 0; k < 3; ++k) d += e.embedding.barycentric[k] * target.delta[e.embedding.corners[size_t(k)]];
      target.delta[e.point] = d;
    }
    float w = 0;
    for (int k = 0; k < 3; ++k)
      w += e.embedding.barycentric[k] * asset_.points[e.embedding.corners[size_t(k)]].jaw_weight;
    asset_.points[e.point].jaw_weight = w;
  }
  // The socket's inner ring and the cavity's rings follow their outer ring partly, so the
  // pouch and funnel do not tear away from a moving lip or lid edge.
  for (int side = 0; side < 2; ++side) {
    const std::vector<uint32_t> loop = eye_loop(side);
    for (size_t i = 0; i < loop.size(); ++i)
      for (Target& target : asset_.targets) target.delta[socket_inner_[size_t(side)][i]] = 0.6f * target.delta[loop[i]];
  }
  for (size_t r = 1; r + 1 < cavity_rings_.size(); ++r)
    for (size_t j = 0; j + 1 < cavity_rings_[r].size(); ++j)
      for (Target& target : asset_.targets)
        target.delta[cavity_rings_[r][j]] = std::pow(0.55f, float(r)) * target.delta[cavity_rings_[0][j]];
}

json FaceBuilder::rig() const {
  auto keys = [](std::initializer_list<std::pair<double, double>> k) {
    json a = json::array();
    for (auto [v, w] : k) a.push_back({v, w});
    return a;
  };
  auto param = [](const char* name, const char* label, const char* group, double min, double max, double def,
                  const char* unit, const char* description) {
    return json{{"name", name}, {"label", label}, {"group", group}, {"min", min},
                {"max", max},   {"default", def}, {"unit", unit},   {"description", description}};
  };
  json parameters = json::array();
  json p;
  p = param("xangle", "Head up/down", "head", -30, 30, 0, "degrees", "Nods the head: + looks up, − looks down.");
  // Each head turn is shared by the neck and the head, as the cervical spine shares it: nodding
  // mostly at the top, tilting mostly lower down.
  p["rotations"] = {{{"joint", "neck"}, {"axis", {1, 0, 0}}, {"degrees_per_unit", -kNeckShareNod}},
                    {{"joint", "head"}, {"axis", {1, 0, 0}}, {"degrees_per_unit", -(1.0 - kNeckShareNod)}}};
  parameters.push_back(p);
  p = param("yangle", "Head left/right", "head", -45, 45, 0, "degrees",
            "Turns the head: + toward the subject's left (the viewer's right).");
  p["rotations"] = {{{"joint", "neck"}, {"axis", {0, 1, 0}}, {"degrees_per_unit", kNeckShareTurn}},
                    {{"joint", "head"}, {"axis", {0, 1, 0}}, {"degrees_per_unit", 1.0 - kNeckShareTurn}}};
  parameters.push_back(p);
  p = param("zangle", "Head tilt", "head", -30, 30, 0, "degrees",
            "Tilts the head toward a shoulder: + counter-clockwise as the viewer sees it.");
  p["rotations"] = {{{"joint", "neck"}, {"axis", {0, 0, 1}}, {"degrees_per_unit", kNeckShareTilt}},
                    {{"joint", "head"}, {"axis", {0, 0, 1}}, {"degrees_per_unit", 1.0 - kNeckShareTilt}}};
  parameters.push_back(p);
  p = param("jawangle", "Jaw open", "mouth", 0, 25, 0, "degrees",
            "Opens the mouth: turns the jaw, lower lip, lower teeth and tongue about the hinge.");
  p["rotations"] = {{{"joint", "jaw"}, {"axis", {1, 0, 0}}, {"degrees_per_unit", 1.0}}};
  parameters.push_back(p);
  p = param("lipwidth", "Lip width", "mouth", -1, 1, 0, "", "+ widens the mouth, − purses the lips (pucker).");
  p["morphs"] = {{{"target", "mouth_wide"}, {"keys", keys({{0, 0}, {1, 1}})}},
                 {{"target", "mouth_pucker"}, {"keys", keys({{-1, 1}, {0, 0}})}}};
  parameters.push_back(p);
  p = param("smile", "Smile", "mouth", -1, 1, 0, "", "+ lifts the mouth corners and cheeks, − turns them down.");
  p["morphs"] = {{{"target", "smile"}, {"keys", keys({{0, 0}, {1, 1}})}},
                 {{"target", "frown"}, {"keys", keys({{-1, 1}, {0, 0}})}}};
  parameters.push_back(p);
  p = param("upperlip", "Upper lip raise", "mouth", 0, 1, 0, "", "Raises the upper lip, baring the upper teeth.");
  p["morphs"] = {{{"target", "upper_lip_raise"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("lipround", "Lip rounding", "mouth", 0, 1, 0, "",
            "Rounds the lips and pushes them forward into an O (oo, oh, w).");
  p["morphs"] = {{{"target", "lip_round"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("lippress", "Lip press", "mouth", 0, 1, 0, "",
            "Presses the closed lips together and thins them (p, b, m).");
  p["morphs"] = {{{"target", "lip_press"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("liptuck", "Lower lip tuck", "mouth", 0, 1, 0, "", "Draws the lower lip up under the upper teeth (f, v).");
  p["morphs"] = {{{"target", "lower_lip_tuck"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("tongueup", "Tongue tip up", "mouth", 0, 1, 0, "",
            "Raises the tongue tip to the ridge behind the upper teeth (t, d, n, l).");
  p["morphs"] = {{{"target", "tongue_up"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("tongueout", "Tongue tip forward", "mouth", 0, 1, 0, "",
            "Pushes the tongue tip forward between the teeth (th).");
  p["morphs"] = {{{"target", "tongue_out"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("eyebrow", "Eyebrows", "eyes", -1, 1, 0, "", "+ raises both brows, − lowers them.");
  p["morphs"] = {{{"target", "brow_up"}, {"keys", keys({{0, 0}, {1, 1}})}},
                 {{"target", "brow_down"}, {"keys", keys({{-1, 1}, {0, 0}})}}};
  parameters.push_back(p);
  p = param("browinner", "Inner brows", "eyes", -1, 1, 0, "",
            "+ raises the inner ends of the brows (worry, sadness), − pulls them down (anger).");
  p["morphs"] = {{{"target", "brow_inner_up"}, {"keys", keys({{0, 0}, {1, 1}})}},
                 {{"target", "brow_inner_down"}, {"keys", keys({{-1, 1}, {0, 0}})}}};
  parameters.push_back(p);
  p = param("browsqueeze", "Brow squeeze", "eyes", 0, 1, 0, "", "Draws the brows together.");
  p["morphs"] = {{{"target", "brow_squeeze"}, {"keys", keys({{0, 0}, {1, 1}})}}};
  parameters.push_back(p);
  p = param("eyelid", "Eyelids", "eyes", 0, 1, 1, "", "1 open, 0 closed.");
  {
    json morphs = json::array();
    const int n = kLidInbetweens;
    for (int k = 1; k <= n; ++k) {
      // Target k is the lid at closure k/n, i.e. at eyelid value 1 − k/n.
      const double at = 1.0 - double(k) / n, step = 1.0 / n;
      json key = json::array();
      if (k < n) key.push_back({at - step, 0.0});
      key.push_back({at, 1.0});
      key.push_back({at + step, 0.0});
      morphs.push_back({{"target", "eyelid_close_" + std::to_string(k)}, {"keys", key}});
    }
    p["morphs"] = morphs;
  }
  parameters.push_back(p);
  p = param("gazeheight", "Gaze up/down", "eyes", -1, 1, 0, "", "Turns the eyes: + up, − down (±20°).");
  p["rotations"] = {{{"joint", "eye_r"}, {"axis", {1, 0, 0}}, {"degrees_per_unit", -20.0}},
                    {{"joint", "eye_l"}, {"axis", {1, 0, 0}}, {"degrees_per_unit", -20.0}}};
  parameters.push_back(p);
  p = param("gazewidth", "Gaze left/right", "eyes", -1, 1, 0, "",
            "Turns the eyes: + toward the subject's left (the viewer's right), ±28°.");
  p["rotations"] = {{{"joint", "eye_r"}, {"axis", {0, 1, 0}}, {"degrees_per_unit", 28.0}},
                    {{"joint", "eye_l"}, {"axis", {0, 1, 0}}, {"degrees_per_unit", 28.0}}};
  parameters.push_back(p);
  p = param("pupil", "Pupil size", "eyes", 0, 1, 0.5, "", "0 constricted, 1 dilated.");
  p["morphs"] = {{{"target", "pupil_constrict"}, {"keys", keys({{0, 1}, {0.5, 0}})}},
                 {{"target", "pupil_dilate"}, {"keys", keys({{0.5, 0}, {1, 1}})}}};
  parameters.push_back(p);
  return json{{"format", "mien-rig"}, {"version", 1}, {"skin_surface", "skin"}, {"parameters", parameters}};
}

}  // namespace face_asset
