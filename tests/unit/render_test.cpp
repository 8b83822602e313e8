#include <cmath>
#include <cstdlib>
#include <thread>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include <functional>
#include <nlohmann/json.hpp>

#include "mien/base/file_io.hpp"
#include "mien/model/deform.hpp"
#include "mien/render/render.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

constexpr int kGoldenSize = 256;

std::unique_ptr<Renderer> make_renderer(ContextKind kind = ContextKind::osmesa) {
  auto renderer = Renderer::create(test::default_model(), kind);
  if (!renderer.ok()) ADD_FAILURE() << renderer.error().message;
  return renderer.ok() ? std::move(renderer).value() : nullptr;
}

Renderer& shared_renderer() {
  static std::unique_ptr<Renderer> renderer = make_renderer();
  return *renderer;
}

Image render(Renderer& renderer, const NamedValues& values, const Scene& scene, int size = kGoldenSize) {
  auto image = renderer.render_parameters(test::with(renderer.model(), values), scene, size, size);
  EXPECT_TRUE(image.ok()) << (image.ok() ? "" : image.error().message);
  return image.ok() ? std::move(image).value() : Image{};
}

Scene scene_in(RenderMode mode) {
  Scene scene = default_scene(*test::default_model());
  scene.mode = mode;
  return scene;
}

struct GoldenCase {
  const char* name;
  RenderMode mode;
  const char* expression;
  NamedValues extra;
};

// Goldens are renders by llvmpipe (Mesa 22.3.6, Debian 12). The same driver reproduces them
// exactly except where its rasteriser threads split a multisampled edge pixel differently, so
// a few silhouette pixels may change by up to a quarter of their range (one of four samples)
// and the mean stays tiny. A real change of the face, the rig or the shading moves hundreds of
// pixels and fails both thresholds. MIEN_UPDATE_GOLDEN=1 rewrites them (say why in the commit).
constexpr int kGoldenMaxDifference = 80;
constexpr double kGoldenMeanDifference = 0.35;

void PrintTo(const GoldenCase& c, std::ostream* os) {
  *os << c.name;
}

class Golden : public ::testing::TestWithParam<GoldenCase> {};

TEST_P(Golden, MatchesTheCommittedImage) {
  const GoldenCase& c = GetParam();
  const FaceModel& model = *test::default_model();
  ParameterValues values = test::default_expressions().find(c.expression)->values;
  values = *apply_named_values(model, values, c.extra);
  auto image = shared_renderer().render_parameters(values, scene_in(c.mode), kGoldenSize, kGoldenSize);
  ASSERT_TRUE(image.ok()) << image.error().message;
  const auto golden_path = test::source_dir() / "tests/golden" / (std::string(c.name) + ".png");
  if (const char* update = std::getenv("MIEN_UPDATE_GOLDEN"); update && std::string(update) == "1") {
    ASSERT_TRUE(write_image(*image, golden_path).ok());
    GTEST_SUCCEED() << "rewrote " << golden_path;
    return;
  }
  auto golden = read_image(golden_path);
  ASSERT_TRUE(golden.ok()) << golden.error().message;
  auto difference = compare_images(*image, *golden);
  ASSERT_TRUE(difference.ok()) << difference.error().message;
  if (difference->max > kGoldenMaxDifference || difference->mean > kGoldenMeanDifference) {
    const auto actual = std::filesystem::temp_directory_path() / (std::string(c.name) + ".actual.png");
    (void)write_image(*image, actual);
    ADD_FAILURE() << c.name << ": max difference " << difference->max << ", mean " << difference->mean << " (see "
                  << actual << ")";
  }
}

INSTANTIATE_TEST_SUITE_P(
    ModesAndExpressions, Golden,
    ::testing::Values(GoldenCase{"wireframe_neutral", RenderMode::wireframe, "neutral", {}},
                      GoldenCase{"flat_neutral", RenderMode::flat, "neutral", {}},
                      GoldenCase{"smooth_neutral", RenderMode::smooth, "neutral", {}},
                      GoldenCase{"textured_neutral", RenderMode::textured, "neutral", {}},
                      GoldenCase{"textured_happy", RenderMode::textured, "happy", {}},
                      GoldenCase{"smooth_surprise", RenderMode::smooth, "surprise", {}},
                      GoldenCase{"smooth_sad", RenderMode::smooth, "sad", {}},
                      GoldenCase{"textured_angry_turned", RenderMode::textured, "angry", {{"yangle", 30}}}),
    [](const auto& info) { return std::string(info.param.name); });

// Mean colour of the pixels that satisfy `select`, and where they are.
struct Region {
  int count = 0;
  double y = 0;
};
template <class Select>
Region find(const Image& image, Select select) {
  Region r;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      if (select(image.pixel(x, y))) {
        ++r.count;
        r.y += y;
      }
  if (r.count) r.y /= r.count;
  return r;
}

TEST(Render, ImagesAreUprightWithHairAboveLips) {
  const Image image = render(shared_renderer(), {}, scene_in(RenderMode::smooth));
  const Region hair = find(image, [](const uint8_t* p) { return p[0] < 90 && p[0] > p[2] + 15 && p[1] < 70; });
  const Region lips = find(image, [](const uint8_t* p) { return p[0] > 150 && p[1] < 110 && p[0] > p[1] + 60; });
  ASSERT_GT(hair.count, 100);
  ASSERT_GT(lips.count, 50);
  EXPECT_LT(hair.y, lips.y) << "the image is upside down";
}

TEST(Render, EveryModeDrawsTheFaceAndTheModesDiffer) {
  std::vector<Image> images;
  for (RenderMode mode : {RenderMode::wireframe, RenderMode::flat, RenderMode::smooth, RenderMode::textured}) {
    images.push_back(render(shared_renderer(), {}, scene_in(mode)));
    const Scene scene = scene_in(mode);
    const Region face =
        find(images.back(), [&](const uint8_t* p) { return std::abs(p[0] - int(scene.background.r * 255)) > 30; });
    EXPECT_GT(face.count, 3000) << render_mode_name(mode);
  }
  for (size_t a = 0; a < images.size(); ++a)
    for (size_t b = a + 1; b < images.size(); ++b)
      // Over the whole image, about half of which is background around the bust.
      EXPECT_GT(compare_images(images[a], images[b])->mean, 0.3) << a << " vs " << b;
}

TEST(Render, TransparentBackgroundHasAlphaAndAntiAliasedEdges) {
  Scene scene = scene_in(RenderMode::smooth);
  scene.transparent = true;
  const Image image = render(shared_renderer(), {}, scene);
  EXPECT_EQ(image.pixel(0, 0)[3], 0);
  EXPECT_EQ(image.pixel(kGoldenSize / 2, kGoldenSize / 2)[3], 255);
  const Region edge = find(image, [](const uint8_t* p) { return p[3] > 0 && p[3] < 255; });
  EXPECT_GT(edge.count, 100) << "no partially covered pixels: MSAA is off";
}

TEST(Render, LightAndMaterialColoursChangeTheImage) {
  Scene red = scene_in(RenderMode::smooth);
  red.light.color = {1.0f, 0.2f, 0.2f};
  red.light.ambient = 0.05f;
  const Image reddish = render(shared_renderer(), {}, red);
  const uint8_t* centre = reddish.pixel(kGoldenSize / 2, kGoldenSize / 2 - 20);
  EXPECT_GT(centre[0], 2 * centre[1]);
  Scene blue_skin = scene_in(RenderMode::smooth);
  blue_skin.diffuse = {0.2f, 0.3f, 0.9f};
  const Image blue = render(shared_renderer(), {}, blue_skin);
  const uint8_t* cheek = blue.pixel(kGoldenSize / 2 - 30, kGoldenSize / 2 + 10);
  EXPECT_GT(cheek[2], cheek[0]);
  Scene moved = scene_in(RenderMode::smooth);
  moved.light.position = {-80.0f, 0.0f, 20.0f};
  EXPECT_GT(
      compare_images(render(shared_renderer(), {}, moved), render(shared_renderer(), {}, scene_in(RenderMode::smooth)))
          ->mean,
      3.0);
  Scene shiny = scene_in(RenderMode::smooth);
  shiny.specular = {1, 1, 1};
  shiny.shininess = 8;
  EXPECT_GT(
      compare_images(render(shared_renderer(), {}, shiny), render(shared_renderer(), {}, scene_in(RenderMode::smooth)))
          ->mean,
      1.0);
}

TEST(Render, NonSquareImagesFrameTheWholeHead) {
  auto image = shared_renderer().render_parameters(default_parameters(*test::default_model()),
                                                   scene_in(RenderMode::smooth), 320, 160);
  ASSERT_TRUE(image.ok());
  EXPECT_EQ(image->width, 320);
  EXPECT_EQ(image->height, 160);
  // The background shows on all four borders: nothing is cut off.
  const uint8_t bg = uint8_t(std::lround(scene_in(RenderMode::smooth).background.r * 255));
  for (int x = 0; x < 320; ++x) {
    EXPECT_NEAR(image->pixel(x, 0)[0], bg, 2);
    EXPECT_NEAR(image->pixel(x, 159)[0], bg, 2);
  }
}

TEST(Render, EglRendersTheSameImageAsOsmesa) {
  auto egl = make_renderer(ContextKind::egl);
  ASSERT_NE(egl, nullptr);
  EXPECT_NE(egl->gl_renderer().find("llvmpipe"), std::string::npos) << egl->gl_renderer();
  const Scene scene = scene_in(RenderMode::textured);
  const Image a = render(*egl, {{"smile", 0.6}}, scene);
  const Image b = render(shared_renderer(), {{"smile", 0.6}}, scene);
  auto d = compare_images(a, b);
  EXPECT_LE(d->max, kGoldenMaxDifference);
  EXPECT_LE(d->mean, kGoldenMeanDifference);
}

TEST(Render, SeveralThreadsRenderAtOnceWithARendererEach) {
  const char* expressions[] = {"happy", "sad", "surprise"};
  std::vector<Image> expected;
  for (const char* e : expressions) {
    auto image = shared_renderer().render_parameters(test::default_expressions().find(e)->values,
                                                     scene_in(RenderMode::textured), 128, 128);
    ASSERT_TRUE(image.ok()) << image.error().message;
    expected.push_back(*image);
  }
  std::vector<Image> results(3);
  std::vector<std::string> errors(3);
  std::vector<std::thread> threads;
  for (int t = 0; t < 3; ++t)
    threads.emplace_back([&, t] {
      auto renderer = Renderer::create(test::default_model());
      if (!renderer.ok()) {
        errors[size_t(t)] = renderer.error().message;
        return;
      }
      for (int i = 0; i < 3; ++i) {
        auto image = (*renderer)->render_parameters(test::default_expressions().find(expressions[t])->values,
                                                    scene_in(RenderMode::textured), 128, 128);
        if (!image.ok()) {
          errors[size_t(t)] = image.error().message;
          return;
        }
        results[size_t(t)] = std::move(image).value();
      }
    });
  for (auto& t : threads) t.join();
  for (int t = 0; t < 3; ++t) {
    ASSERT_EQ(errors[size_t(t)], "");
    EXPECT_LE(compare_images(results[size_t(t)], expected[size_t(t)])->mean, kGoldenMeanDifference);
  }
}

// Where a surface's vertices land in the picture, in normalised device coordinates.
struct Footprint {
  glm::vec2 min{INFINITY}, max{-INFINITY};
  float width() const { return max.x - min.x; }
  float height() const { return max.y - min.y; }
  bool inside(float edge = 1.0f) const { return min.x >= -edge && min.y >= -edge && max.x <= edge && max.y <= edge; }
};
Footprint footprint(const glm::mat4& view_projection, const std::vector<glm::vec3>& positions,
                    const std::vector<uint32_t>& vertices) {
  Footprint f;
  for (uint32_t v : vertices) {
    const glm::vec4 clip = view_projection * glm::vec4(positions[v], 1.0f);
    const glm::vec2 ndc = glm::vec2(clip) / clip.w;
    f.min = glm::min(f.min, ndc);
    f.max = glm::max(f.max, ndc);
  }
  return f;
}
std::vector<uint32_t> surface_vertices(const FaceModel& model, const char* name) {
  const Surface& s = model.surfaces[size_t(model.find_surface(name))];
  std::vector<uint32_t> out(model.indices.begin() + s.first_index,
                            model.indices.begin() + s.first_index + s.index_count);
  return out;
}

TEST(Framing, TheFaceFramingShowsBrowsToChinAndMakesTheMouthReadable) {
  const FaceModel& model = *test::default_model();
  Renderer& r = shared_renderer();
  const auto rest = deform(model, default_parameters(model));
  const auto open = deform(model, test::with(model, {{"jawangle", 25}}));
  const auto raised = deform(model, test::with(model, {{"eyebrow", 1}}));
  ASSERT_TRUE(rest.ok() && open.ok() && raised.ok());
  const auto lips = surface_vertices(model, "lips"), brows = surface_vertices(model, "eyebrows");
  for (const CameraView view :
       {CameraView{0, 0, Framing::face}, CameraView{35, 0, Framing::face}, CameraView{0, 15, Framing::face}}) {
    const glm::mat4 vp = r.view_projection(512, 512, view);
    SCOPED_TRACE(testing::Message() << "camera " << view.azimuth << "," << view.elevation);
    // The raised brows and the open chin stay in the picture.
    EXPECT_TRUE(footprint(vp, raised->positions, brows).inside(0.98f));
    EXPECT_TRUE(footprint(vp, open->positions, model.framed(Framing::face).vertices).inside(0.98f));
  }
  const glm::mat4 face = r.view_projection(512, 512, {0, 0, Framing::face});
  const glm::mat4 bust = r.view_projection(512, 512, {0, 0, Framing::bust});
  const Footprint close = footprint(face, rest->positions, lips), far = footprint(bust, rest->positions, lips);
  // At 512², the mouth is 100 pixels wide or more (it was 60 when every picture framed the bust).
  EXPECT_GE(close.width() * 256.0f, 100.0f);
  EXPECT_GT(close.width(), 1.8f * far.width());
  // Brows to chin fill most of the picture's height.
  const Footprint face_region = footprint(face, rest->positions, model.framed(Framing::face).vertices);
  EXPECT_GT(face_region.height(), 1.35f) << "of the 2 the picture spans";
}

TEST(Framing, TheHeadFramingShowsTheHeadAndTheBustEveryTurn) {
  const FaceModel& model = *test::default_model();
  Renderer& r = shared_renderer();
  const auto rest = deform(model, default_parameters(model));
  ASSERT_TRUE(rest.ok());
  const glm::mat4 head = r.view_projection(512, 512, {0, 0, Framing::head});
  const glm::mat4 bust = r.view_projection(512, 512, {0, 0, Framing::bust});
  const Footprint whole = footprint(head, rest->positions, model.framed(Framing::head).vertices);
  EXPECT_TRUE(whole.inside(0.99f));
  EXPECT_GT(whole.height(), 1.3f * footprint(bust, rest->positions, model.framed(Framing::head).vertices).height());
  // The neck is not the head's: the shoulders go on past the bottom edge.
  EXPECT_LT(footprint(head, rest->positions, surface_vertices(model, "shirt")).min.y, -1.5f);
  // The bust keeps the head in the picture at every turn's extreme.
  for (const double x : {-30.0, 30.0})
    for (const double y : {-45.0, 45.0}) {
      const auto turned = deform(model, test::with(model, {{"xangle", x}, {"yangle", y}, {"zangle", 30}}));
      ASSERT_TRUE(turned.ok());
      EXPECT_TRUE(footprint(bust, turned->positions, model.framed(Framing::head).vertices).inside(1.0f));
    }
}

// Zoom scales what a framing shows about its centre: 2 shows the face twice as large, 0.5 half
// as large, and however close it comes the camera stays outside what it frames (the nose is
// drawn, not clipped by the near plane).
TEST(Framing, ZoomScalesWhatTheFramingShowsAndNeverEntersTheHead) {
  const FaceModel& model = *test::default_model();
  Renderer& r = shared_renderer();
  const auto rest = deform(model, default_parameters(model));
  ASSERT_TRUE(rest.ok());
  const auto lips = surface_vertices(model, "lips");
  for (const Framing framing : kFramings) {
    SCOPED_TRACE(framing_name(framing));
    const auto lips_width = [&](float zoom) {
      CameraView view{0, 0, framing};
      view.zoom = zoom;
      return footprint(r.view_projection(512, 512, view), rest->positions, lips).width();
    };
    const float one = lips_width(1.0f);
    EXPECT_GT(lips_width(2.0f), 1.7f * one);
    EXPECT_LT(lips_width(0.5f), 0.6f * one);
    EXPECT_GT(lips_width(4.0f), lips_width(2.0f));
  }
  // Right up close, the nose's tip is still in front of the near plane: it is drawn.
  Scene scene = scene_in(RenderMode::smooth);
  scene.camera = {0, 0, Framing::face};
  scene.camera.zoom = float(kMaxCameraZoom);
  const Image close = render(shared_renderer(), {}, scene, 128);
  const auto centre = [&](const Image& image) {
    const uint8_t* p = image.pixel(image.width / 2, image.height / 2);
    return glm::vec3(p[0], p[1], p[2]);
  };
  EXPECT_GT(glm::distance(centre(close), 255.0f * scene.background), 40.0f) << "the middle shows skin";
  // Out of its range, zoom is an error that names it.
  scene.camera.zoom = 5.0f;
  const Status invalid = validate_scene(scene);
  ASSERT_FALSE(invalid.ok());
  EXPECT_NE(invalid.error().message.find("camera.zoom"), std::string::npos);
}

TEST(Framing, EachFramingDrawsADifferentPictureAndNamesRoundTrip) {
  Scene scene = scene_in(RenderMode::smooth);
  std::vector<Image> images;
  for (Framing f : kFramings) {
    EXPECT_EQ(parse_framing(framing_name(f)), f);
    scene.camera.framing = f;
    images.push_back(render(shared_renderer(), {}, scene, 128));
  }
  EXPECT_EQ(parse_framing("close"), std::nullopt);
  for (size_t a = 0; a < images.size(); ++a)
    for (size_t b = a + 1; b < images.size(); ++b) EXPECT_GT(compare_images(images[a], images[b])->mean, 5.0);
  // A framing is a camera, not a cache key of its own: going back draws the first picture again.
  scene.camera.framing = kFramings[0];
  EXPECT_EQ(compare_images(render(shared_renderer(), {}, scene, 128), images[0])->max, 0);
}

// The default head without one of its shading parameters (extras.mien `key`: wrap or gloss),
// loaded from a copy of the asset: what the same renderer draws with plain Lambert, or with one
// shininess for every surface.
// A copy of the default head whose glTF `edit` changed, loaded from `dir`.
std::shared_ptr<const FaceModel> edited_head(const std::filesystem::path& dir,
                                             const std::function<void(nlohmann::json&)>& edit) {
  std::filesystem::create_directories(dir);
  for (const auto& entry : std::filesystem::directory_iterator(default_face_path().parent_path()))
    if (entry.path().extension() != ".gltf")
      std::filesystem::copy_file(entry.path(), dir / entry.path().filename(),
                                 std::filesystem::copy_options::overwrite_existing);
  std::ifstream in(default_face_path());
  nlohmann::json gltf = nlohmann::json::parse(in);
  edit(gltf);
  const auto file = dir / "face.gltf";
  std::ofstream(file) << gltf.dump();
  auto model = FaceModel::load(file);
  EXPECT_TRUE(model.ok()) << (model.ok() ? "" : model.error().message);
  return model.ok() ? *model : nullptr;
}

// The default head with one of its materials' shading extras (extras.mien.`key`) taken away.
std::shared_ptr<const FaceModel> plain_shaded_head(const std::filesystem::path& dir, const char* key) {
  return edited_head(dir, [&](nlohmann::json& gltf) {
    for (auto& material : gltf["materials"]) material["extras"]["mien"].erase(key);
  });
}

// Skin lets light wrap past the terminator, red furthest, so the shadow side of a face lit from
// the side is softer and warmer than Lambert makes it; the eyes' highlight is small and sharp.
TEST(Shading, SkinWrapsLightWarmlyAndTheEyesAreWet) {
  const auto plain = plain_shaded_head(std::filesystem::temp_directory_path() / "mien-no-wrap", "wrap");
  const auto dry = plain_shaded_head(std::filesystem::temp_directory_path() / "mien-no-gloss", "gloss");
  ASSERT_NE(plain, nullptr);
  ASSERT_NE(dry, nullptr);
  auto plain_renderer = Renderer::create(plain), dry_renderer = Renderer::create(dry);
  ASSERT_TRUE(plain_renderer.ok() && dry_renderer.ok());
  Scene side = scene_in(RenderMode::smooth);
  side.camera.framing = Framing::face;
  side.light.position = {80, 10, 10};
  const ParameterValues rest = default_parameters(*test::default_model());
  const Image wrapped = *shared_renderer().render_parameters(rest, side, 256, 256);
  const Image lambert = *(*plain_renderer)->render_parameters(rest, side, 256, 256);
  glm::dvec3 added(0.0);
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x)
      for (int c = 0; c < 3; ++c) added[c] += int(wrapped.pixel(x, y)[c]) - int(lambert.pixel(x, y)[c]);
  EXPECT_GT(added.r, 0.0) << "the wrapped light adds light";
  EXPECT_GT(added.r, 1.4 * added.g) << "and it is red, as light scattered under skin is";
  EXPECT_GT(added.g, 1.2 * added.b);
  // The eyes: a sharper highlight (the same peak, a faster fall-off), so the plain head's broad
  // highlight is brighter than the wet one around it, and nowhere much darker.
  Scene front = scene_in(RenderMode::smooth);
  front.camera.framing = Framing::face;
  const Image wet = *shared_renderer().render_parameters(rest, front, 512, 512);
  const Image dull = *(*dry_renderer)->render_parameters(rest, front, 512, 512);
  int broader = 0, brighter = 0;
  for (int y = 0; y < 512; ++y)
    for (int x = 0; x < 512; ++x) {
      const int w = wet.pixel(x, y)[1], d = dull.pixel(x, y)[1];
      broader += d > w + 20;
      brighter += w > d + 20;
    }
  EXPECT_GT(broader, 30) << "the eyes' highlight is no sharper than the scene's";
  EXPECT_LT(brighter, broader / 4);
}

// The baked occlusion (COLOR_0) darkens what the sky barely reaches, and only that: with the jaw
// open, the mouth's inside and the skin under the chin, and nothing brighter but a few
// silhouette pixels; the front teeth stay white.
TEST(Shading, BakedOcclusionDarkensTheMouthAndUnderTheChinButNotTheTeeth) {
  const auto open_sky =
      edited_head(std::filesystem::temp_directory_path() / "mien-no-occlusion", [](nlohmann::json& g) {
        for (auto& mesh : g["meshes"])
          for (auto& primitive : mesh["primitives"]) primitive["attributes"].erase("COLOR_0");
      });
  ASSERT_NE(open_sky, nullptr);
  ASSERT_TRUE(open_sky->vertex_colors.empty());
  auto plain = Renderer::create(open_sky);
  ASSERT_TRUE(plain.ok());
  Scene scene = scene_in(RenderMode::textured);
  scene.camera.framing = Framing::face;
  const ParameterValues open = test::with(*test::default_model(), {{"jawangle", 12}});
  const Image shaded = *shared_renderer().render_parameters(open, scene, 384, 384);
  const Image lit = *(*plain)->render_parameters(open, scene, 384, 384);
  int darker = 0, brighter = 0, teeth = 0;
  double teeth_lit = 0, teeth_shaded = 0;
  for (int y = 0; y < 384; ++y)
    for (int x = 0; x < 384; ++x) {
      const int a = shaded.pixel(x, y)[1], b = lit.pixel(x, y)[1];
      darker += a < b - 12;
      brighter += a > b + 2;
      const auto p = lit.pixel(x, y);
      if (p[0] > 200 && p[1] > 195 && p[2] > 170) {  // ivory: a tooth in the open-sky picture
        ++teeth;
        teeth_lit += b;
        teeth_shaded += a;
      }
    }
  EXPECT_GT(darker, 1500) << "the mouth's inside and under the chin are darker";
  EXPECT_LT(brighter, 100) << "a few silhouette pixels at most";
  ASSERT_GT(teeth, 100);
  EXPECT_GT(teeth_shaded / teeth_lit, 0.8) << "the front teeth are in the light";
}

// Hair shines in a band across its strands (Kajiya and Kay), not in a round spot: with
// anisotropy its highlight is wider than it is tall, and wider than the round one.
TEST(Shading, HairShinesInABandAcrossItsStrands) {
  const auto round = plain_shaded_head(std::filesystem::temp_directory_path() / "mien-no-anisotropy", "anisotropy");
  ASSERT_NE(round, nullptr);
  auto round_renderer = Renderer::create(round);
  ASSERT_TRUE(round_renderer.ok());
  Scene scene = scene_in(RenderMode::smooth);
  scene.camera.framing = Framing::head;
  scene.camera.azimuth = 30;
  scene.camera.elevation = 15;
  scene.light.position = {20, 40, 40};
  Scene matte = scene;
  matte.specular = {0, 0, 0};
  const ParameterValues rest = default_parameters(*test::default_model());
  constexpr int kSize = 384;
  struct Lit {
    Image shiny, dull;
  };
  auto light = [&](Renderer& r) {
    return Lit{*r.render_parameters(rest, scene, kSize, kSize), *r.render_parameters(rest, matte, kSize, kSize)};
  };
  const Lit strands = light(shared_renderer()), spot = light(**round_renderer);
  // The box of the hair's pixels the specular light brightens (only the hair differs between
  // the two heads).
  auto extent = [&](const Lit& lit) {
    int x0 = kSize, x1 = -1, y0 = kSize, y1 = -1;
    for (int y = 0; y < kSize; ++y)
      for (int x = 0; x < kSize; ++x) {
        const bool hair = std::abs(int(strands.shiny.pixel(x, y)[1]) - int(spot.shiny.pixel(x, y)[1])) > 2 ||
                          strands.dull.pixel(x, y)[1] != spot.dull.pixel(x, y)[1];
        if (!hair || lit.shiny.pixel(x, y)[1] <= lit.dull.pixel(x, y)[1] + 12) continue;
        x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
      }
    return glm::ivec2(x1 - x0 + 1, y1 - y0 + 1);
  };
  const glm::ivec2 band = extent(strands), round_spot = extent(spot);
  EXPECT_GT(band.x, 1.5 * band.y) << "the band runs across the strands";
  EXPECT_GT(band.x, round_spot.x);
}

TEST(Render, InvalidRequestsAreErrors) {
  Renderer& r = shared_renderer();
  const ParameterValues defaults = default_parameters(r.model());
  // The caller's values out of range are its input's fault (the server would answer 422); the
  // messages are what the command line prints, so their words are checked too.
  EXPECT_EQ(r.render_parameters(defaults, scene_in(RenderMode::smooth), 8, 256).error().code, ErrorCode::invalid_input);
  Scene dim = scene_in(RenderMode::smooth);
  dim.light.ambient = 2;
  EXPECT_EQ(r.render_parameters(defaults, dim, 64, 64).error().code, ErrorCode::invalid_input);
  EXPECT_EQ(r.render_parameters(defaults, scene_in(RenderMode::smooth), 8, 256).error().message,
            "width: value 8 is outside its range 16..4096");
  EXPECT_EQ(r.render_parameters(defaults, scene_in(RenderMode::smooth), 256, 5000).error().message,
            "height: value 5000 is outside its range 16..4096");
  Scene bad = scene_in(RenderMode::smooth);
  bad.shininess = 0;
  EXPECT_EQ(r.render_parameters(defaults, bad, 64, 64).error().message,
            "shininess: value 0 is outside its range 1..256");
  bad = scene_in(RenderMode::smooth);
  bad.light.color = {2, 0, 0};
  EXPECT_EQ(r.render_parameters(defaults, bad, 64, 64).error().message,
            "light.color: component 2 is outside its range 0..1");
  ParameterValues out_of_range = defaults;
  out_of_range[0] = 99;
  EXPECT_EQ(r.render_parameters(out_of_range, scene_in(RenderMode::smooth), 64, 64).error().message,
            "parameter 'xangle': value 99 is outside its range -30..30");
  std::vector<glm::vec3> few(3);
  EXPECT_EQ(r.render(few, few, scene_in(RenderMode::smooth), 64, 64).error().message,
            "render: expected " + std::to_string(r.model().vertex_count()) + " positions and normals");
  EXPECT_EQ(parse_render_mode("shaded"), std::nullopt);
  EXPECT_EQ(parse_render_mode("textured"), RenderMode::textured);
}

}  // namespace
}  // namespace mien
