#include "cli/frame_options.hpp"

#include <cstdlib>

#include "mien/animation/lipsync.hpp"

namespace mien::cli {

void add_frame_options(CLI::App& c, FrameOptions& o) {
  c.add_option("--model", o.model,
               "Your own avatar (.glb, or .gltf with its files beside it) instead of the default head: ARKit, Oculus "
               "viseme or VRM names drive it");
  c.add_option("--expression", o.expression, "Start from a preset: neutral, fear, sad, tired, surprise, angry, happy");
  c.add_option("--blend", o.blend, "Blend presets, e.g. fear=0.5,sad=0.5 (weights 0..1)");
  c.add_option("--viseme", o.viseme,
               "Shape the mouth as a viseme: sil, PP, FF, TH, DD, kk, CH, SS, nn, RR, aa, E, ih, oh, ou");
  c.add_option("--set", o.set, "Set parameters on top, e.g. jawangle=12,smile=0.5");
  c.add_option("--mode", o.mode, "wireframe, flat, smooth or textured")->capture_default_str();
  c.add_option("--width", o.width, "Image width in pixels (16..4096)")->capture_default_str();
  c.add_option("--height", o.height, "Image height in pixels (16..4096)")->capture_default_str();
  c.add_option("--camera", o.camera,
               "Orbit the camera: azimuth,elevation in degrees (e.g. 90,0 the left profile, 0,-40 from below)");
  c.add_option("--framing", o.framing,
               "How close the camera stands: face (brows to chin), head, or bust (the head and neck, every head turn "
               "in the picture). Default: face with --viseme, else bust");
  c.add_option("--zoom", o.zoom,
               "Scale what the framing shows: 2 shows half as much, 0.5 twice as much (0.25..4, default 1)");
  c.add_option("--light-pos", o.light_pos, "Light position x,y,z in centimetres (model space)");
  c.add_option("--light-color", o.light_color, "Light colour r,g,b in 0..1");
  c.add_option("--ambient", o.ambient, "Ambient light level 0..1");
  c.add_option("--diffuse", o.diffuse, "Skin diffuse colour r,g,b in 0..1");
  c.add_option("--specular", o.specular, "Specular colour r,g,b in 0..1");
  c.add_option("--shininess", o.shininess, "Specular exponent 1..256");
  c.add_option("--background", o.background, "Background colour r,g,b in 0..1, or 'transparent'");
  c.add_option("--context", o.context, "OpenGL context: osmesa or egl")->capture_default_str();
}

Result<ParameterValues> base_parameters(const FrameOptions& o, const LoadedModel& loaded) {
  const FaceModel& model = *loaded.model;
  if (!o.expression.empty() && !o.blend.empty()) return Error{"use --expression or --blend, not both"};
  ParameterValues parameters = loaded.expressions.neutral().values;
  if (!o.expression.empty()) {
    const Expression* e = loaded.expressions.find(o.expression);
    if (!e) {
      std::string names;
      for (const auto& x : loaded.expressions.expressions()) names += (names.empty() ? "" : ", ") + x.name;
      return Error{"--expression: unknown expression '" + o.expression + "' (known: " + names + ")"};
    }
    parameters = e->values;
  }
  if (!o.blend.empty()) {
    auto weights = parse_assignments(o.blend, "--blend");
    if (!weights.ok()) return weights.error();
    auto blended = blend_expressions(model, loaded.expressions, *weights);
    if (!blended.ok()) return Error{"--blend: " + blended.error().message};
    parameters = std::move(blended).value();
  }
  if (!o.viseme.empty()) {
    const auto lipsync = LipSync::shared(model);
    if (!lipsync) return Error{"--viseme: this face has no visemes"};
    const Expression* v = lipsync->visemes().find(o.viseme);
    if (!v) {
      std::string names;
      for (const auto& x : lipsync->visemes().expressions()) names += (names.empty() ? "" : ", ") + x.name;
      return Error{"--viseme: unknown viseme '" + o.viseme + "' (known: " + names + ")"};
    }
    // The viseme's mouth replaces the mouth parameters it sets; the rest of the face stays.
    const ParameterValues& rest = lipsync->visemes().neutral().values;
    for (size_t p = 0; p < parameters.size(); ++p)
      if (v->values[p] != rest[p] || model.parameters[p].group == "mouth") {
        const bool expression_owned = model.parameters[p].name == "smile" || model.parameters[p].name == "upperlip";
        if (!expression_owned) parameters[p] = v->values[p];
      }
  }
  if (!o.set.empty()) {
    auto assignments = parse_assignments(o.set, "--set");
    if (!assignments.ok()) return assignments.error();
    auto applied = apply_named_values(model, parameters, *assignments);
    if (!applied.ok()) return Error{"--set: " + applied.error().message};
    parameters = std::move(applied).value();
  }
  return parameters;
}

Result<Scene> scene_from(const FrameOptions& o, const FaceModel& model, bool keeps_alpha,
                         std::string_view format_name) {
  const auto mode = parse_render_mode(o.mode);
  if (!mode) return Error{"--mode must be wireframe, flat, smooth or textured, got '" + o.mode + "'"};
  if (Status s = validate_image_size(o.width, o.height); !s.ok()) return Error{"--" + s.error().message};
  Scene scene = default_scene(model);
  scene.mode = *mode;
  struct VecOption {
    const std::string& text;
    const char* name;
    glm::vec3* target;
  };
  for (const VecOption& v :
       {VecOption{o.light_pos, "--light-pos", &scene.light.position},
        VecOption{o.light_color, "--light-color", &scene.light.color},
        VecOption{o.diffuse, "--diffuse", &scene.diffuse}, VecOption{o.specular, "--specular", &scene.specular}}) {
    if (v.text.empty()) continue;
    auto parsed = parse_vec3(v.text, v.name);
    if (!parsed.ok()) return parsed.error();
    *v.target = *parsed;
  }
  if (o.background == "transparent") {
    if (!keeps_alpha)
      return Error{"--background transparent needs .png or .webp; " + std::string(format_name) +
                   " has no alpha channel"};
    scene.transparent = true;
  } else if (!o.background.empty()) {
    auto parsed = parse_vec3(o.background, "--background");
    if (!parsed.ok()) return Error{parsed.error().message + " or 'transparent'"};
    scene.background = *parsed;
  }
  if (!o.camera.empty()) {
    const auto comma = o.camera.find(',');
    char* end = nullptr;
    const double azimuth = std::strtod(o.camera.c_str(), &end);
    const bool azimuth_read = end == o.camera.c_str() + comma;
    const double elevation = comma == std::string::npos ? 0.0 : std::strtod(o.camera.c_str() + comma + 1, &end);
    if (comma == std::string::npos || !azimuth_read || end == o.camera.c_str() + comma + 1 || *end != '\0')
      return Error{"--camera must be azimuth,elevation in degrees, e.g. 90,0; got '" + o.camera + "'"};
    scene.camera.azimuth = float(azimuth);
    scene.camera.elevation = float(elevation);
  }
  if (!o.framing.empty()) {
    const auto framing = parse_framing(o.framing);
    if (!framing) return Error{"--framing must be face, head or bust, got '" + o.framing + "'"};
    scene.camera.framing = *framing;
  } else if (!o.viseme.empty()) {
    scene.camera.framing = Framing::face;  // a mouth shape reads in a close-up
  }
  if (o.zoom) scene.camera.zoom = float(*o.zoom);
  if (o.shininess >= 0) scene.shininess = float(o.shininess);
  if (o.ambient >= 0) scene.light.ambient = float(o.ambient);
  if (Status s = validate_scene(scene); !s.ok()) return s.error();
  return scene;
}

Result<ContextKind> context_from(const FrameOptions& o) {
  const auto context = parse_context_kind(o.context);
  if (!context) return Error{"--context must be osmesa or egl, got '" + o.context + "'"};
  return *context;
}

}  // namespace mien::cli
