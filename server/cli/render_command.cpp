#include <cstdio>
#include <memory>
#include <string>

#include "cli/cli_common.hpp"
#include "cli/commands.hpp"
#include "mien/image.hpp"
#include "mien/render.hpp"

namespace mien::cli {
namespace {

struct RenderOptions {
  std::string expression, blend, set, mode = "smooth", light_pos, light_color, diffuse, specular, background, out;
  std::string context = "osmesa";
  int width = kDefaultImageSize, height = kDefaultImageSize;
  double shininess = -1, ambient = -1;
};

int run_render(const RenderOptions& o) {
  if (o.out.empty()) return fail("render: --out FILE is required", kExitUsage);
  const auto format = image_format_from_path(o.out);
  if (!format || *format == ImageFormat::gif || *format == ImageFormat::tiff)
    return fail("render: --out must end in .png, .bmp, .jpg or .webp, got '" + o.out + "'", kExitUsage);
  if (!o.expression.empty() && !o.blend.empty())
    return fail("render: use --expression or --blend, not both", kExitUsage);
  const auto mode = parse_render_mode(o.mode);
  if (!mode)
    return fail("render: --mode must be wireframe, flat, smooth or textured, got '" + o.mode + "'", kExitUsage);
  const auto context = parse_context_kind(o.context);
  if (!context) return fail("render: --context must be osmesa or egl, got '" + o.context + "'", kExitUsage);
  if (Status s = validate_image_size(o.width, o.height); !s.ok())
    return fail("render: --" + s.error().message, kExitUsage);

  auto loaded = load_default_model();
  if (!loaded.ok()) return fail(loaded.error().message);
  const FaceModel& model = *loaded->model;

  ParameterValues parameters = loaded->expressions.neutral().values;
  if (!o.expression.empty()) {
    const Expression* e = loaded->expressions.find(o.expression);
    if (!e) {
      std::string names;
      for (const auto& x : loaded->expressions.expressions()) names += (names.empty() ? "" : ", ") + x.name;
      return fail("render: --expression: unknown expression '" + o.expression + "' (known: " + names + ")", kExitUsage);
    }
    parameters = e->values;
  }
  if (!o.blend.empty()) {
    auto weights = parse_assignments(o.blend, "--blend");
    if (!weights.ok()) return fail("render: " + weights.error().message, kExitUsage);
    auto blended = blend_expressions(model, loaded->expressions, *weights);
    if (!blended.ok()) return fail("render: --blend: " + blended.error().message, kExitUsage);
    parameters = std::move(blended).value();
  }
  if (!o.set.empty()) {
    auto assignments = parse_assignments(o.set, "--set");
    if (!assignments.ok()) return fail("render: " + assignments.error().message, kExitUsage);
    auto applied = apply_named_values(model, parameters, *assignments);
    if (!applied.ok()) return fail("render: --set: " + applied.error().message, kExitUsage);
    parameters = std::move(applied).value();
  }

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
    if (!parsed.ok()) return fail("render: " + parsed.error().message, kExitUsage);
    *v.target = *parsed;
  }
  if (o.background == "transparent") {
    if (!image_format_keeps_alpha(*format))
      return fail("render: --background transparent needs .png or .webp; " + std::string(image_format_name(*format)) +
                      " has no alpha channel",
                  kExitUsage);
    scene.transparent = true;
  } else if (!o.background.empty()) {
    auto parsed = parse_vec3(o.background, "--background");
    if (!parsed.ok()) return fail("render: " + parsed.error().message + " or 'transparent'", kExitUsage);
    scene.background = *parsed;
  }
  if (o.shininess >= 0) scene.shininess = float(o.shininess);
  if (o.ambient >= 0) scene.light.ambient = float(o.ambient);
  if (Status s = validate_scene(scene); !s.ok()) return fail("render: " + s.error().message, kExitUsage);

  auto renderer = Renderer::create(loaded->model, *context);
  if (!renderer.ok()) return fail("render: " + renderer.error().message);
  auto image = (*renderer)->render_parameters(parameters, scene, o.width, o.height);
  if (!image.ok()) return fail("render: " + image.error().message);
  if (Status s = write_image(*image, o.out); !s.ok()) return fail("render: " + s.error().message);
  return 0;
}

}  // namespace

Command add_render_command(CLI::App& app) {
  auto options = std::make_shared<RenderOptions>();
  CLI::App* c = app.add_subcommand("render", "Render one frame of the face to an image file");
  c->add_option("--expression", options->expression,
                "Start from a preset: neutral, fear, sad, tired, surprise, angry, happy");
  c->add_option("--blend", options->blend, "Blend presets, e.g. fear=0.5,sad=0.5 (weights 0..1)");
  c->add_option("--set", options->set, "Set parameters on top, e.g. jawangle=12,smile=0.5");
  c->add_option("--mode", options->mode, "wireframe, flat, smooth or textured")->capture_default_str();
  c->add_option("--width", options->width, "Image width in pixels (16..4096)")->capture_default_str();
  c->add_option("--height", options->height, "Image height in pixels (16..4096)")->capture_default_str();
  c->add_option("--light-pos", options->light_pos, "Light position x,y,z in centimetres (model space)");
  c->add_option("--light-color", options->light_color, "Light colour r,g,b in 0..1");
  c->add_option("--ambient", options->ambient, "Ambient light level 0..1");
  c->add_option("--diffuse", options->diffuse, "Skin diffuse colour r,g,b in 0..1");
  c->add_option("--specular", options->specular, "Specular colour r,g,b in 0..1");
  c->add_option("--shininess", options->shininess, "Specular exponent 1..256");
  c->add_option("--background", options->background, "Background colour r,g,b in 0..1, or 'transparent'");
  c->add_option("--context", options->context, "OpenGL context: osmesa or egl")->capture_default_str();
  c->add_option("--out", options->out, "Output file: .png, .bmp, .jpg or .webp");
  return [options]() { return run_render(*options); };
}

}  // namespace mien::cli
