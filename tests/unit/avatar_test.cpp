// Your own avatar in (mien/io/avatar.hpp): the test avatars tools/test_avatar makes (the default
// head rebuilt as a Ready Player Me-style glb: four meshes, ARKit-named targets, a skeleton with
// Hips … Head, LeftEye, RightEye, no jaw bone), plain, quantised, with WebP textures, and
// compressed by meshoptimizer and by Draco. Loaded,
// their rig derived from the names, they move as the default head does in each pose whose shape
// they carry, and bad files get reasons.
#include <gtest/gtest.h>
#include <tiny_gltf.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <fstream>
#include <iterator>

#include "mien/animation/animation.hpp"
#include "mien/animation/lipsync.hpp"
#include "mien/io/avatar.hpp"
#include "mien/io/gltf_export.hpp"
#include "mien/model/deform.hpp"
#include "mien/model/parameters.hpp"
#include "mien/render/render.hpp"
#include "mien/speech/prosody.hpp"
#include "mien/speech/speech.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

const FaceModel& reference() {
  return *test::default_model();
}

const std::filesystem::path& avatars() {
  static const std::filesystem::path dir = [] {
    auto d = test::temporary_directory("avatars");
    const std::string command = std::string(MIEN_TEST_MAKE_AVATAR) + " " + d.string();
    EXPECT_EQ(std::system(command.c_str()), 0) << command;
    return d;
  }();
  return dir;
}

std::vector<uint8_t> bytes_of(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A clip of `input` as espeak-ng said it, with its prosody.
SpeechClip spoken_clip(const SpeechInput& input, const Synthesis& said) {
  SpeechClip clip;
  clip.id = "c";
  clip.input = input;
  clip.duration = said.duration;
  clip.phonemes = said.phonemes;
  clip.prosody = synthesis_prosody(input, said);
  return clip;
}

std::shared_ptr<const FaceModel> avatar(const std::string& file) {
  auto loaded = load_avatar(bytes_of(avatars() / file), reference(), file, avatars() / (file + ".textures"));
  EXPECT_TRUE(loaded.ok()) << (loaded.ok() ? "" : loaded.error().message);
  return loaded.ok() ? *loaded : nullptr;
}

// The avatar's vertex of each default vertex: surfaces matched by material, vertices in order.
std::vector<uint32_t> correspondence(const FaceModel& a) {
  std::vector<uint32_t> out(reference().vertex_count());
  for (const Surface& s : reference().surfaces) {
    const auto found = std::find_if(a.surfaces.begin(), a.surfaces.end(),
                                    [&](const Surface& t) { return t.material.name == s.material.name; });
    EXPECT_NE(found, a.surfaces.end()) << s.name;
    if (found == a.surfaces.end()) continue;
    EXPECT_EQ(found->vertex_count, s.vertex_count) << s.name;
    for (uint32_t i = 0; i < s.vertex_count; ++i) out[s.first_vertex + i] = found->first_vertex + i;
  }
  return out;
}

double worst_difference(const FaceModel& a, const NamedValues& pose) {
  const auto map = correspondence(a);
  auto want = deform(reference(), test::with(reference(), pose));
  ParameterValues values = default_parameters(a);
  for (const auto& [name, value] : pose) values[size_t(a.find_parameter(name))] = value;
  auto got = deform(a, values);
  double worst = 0;
  for (size_t v = 0; v < map.size(); ++v)
    worst = std::max(worst, double(glm::length(got->positions[map[v]] - want->positions[v])));
  return worst;
}

TEST(Avatar, TheRigComesFromTheNamesOfItsShapesAndBones) {
  const auto a = avatar("avatar.glb");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->vertex_count(), reference().vertex_count());
  EXPECT_EQ(a->triangle_count(), reference().triangle_count());
  for (const char* joint : {"root", "neck", "head", "eye_l", "eye_r"}) EXPECT_GE(a->find_joint(joint), 0) << joint;
  EXPECT_LT(a->find_joint("jaw"), 0);
  // The default head's parameters, then one per viseme shape (Ready Player Me's viseme_*).
  ASSERT_EQ(a->parameters.size(), reference().parameters.size() + kVisemeShapes.size());
  for (size_t p = 0; p < reference().parameters.size(); ++p)
    EXPECT_EQ(a->parameters[p].name, reference().parameters[p].name);
  for (size_t v = 0; v < kVisemeShapes.size(); ++v)
    EXPECT_EQ(a->parameters[reference().parameters.size() + v].name, kVisemeShapes[v].shape);
  auto targets_of = [&](const char* parameter) {
    std::set<std::string> names;
    for (const MorphDriver& d : a->parameters[size_t(a->find_parameter(parameter))].morphs)
      names.insert(a->targets[size_t(d.target)].name);
    return names;
  };
  EXPECT_EQ(targets_of("jawangle"), std::set<std::string>{"jawOpen"});
  EXPECT_EQ(targets_of("smile"),
            (std::set<std::string>{"mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft", "mouthFrownRight"}));
  EXPECT_EQ(targets_of("eyelid"), (std::set<std::string>{"eyeBlinkLeft", "eyeBlinkRight"}));
  EXPECT_EQ(targets_of("viseme_aa"), std::set<std::string>{"viseme_aa"});
  EXPECT_TRUE(targets_of("viseme_sil").empty());  // the rest: a shape that moves nothing
  // A turn is shared by the Neck and Head bones as by the default head's neck and head.
  const Parameter& yangle = a->parameters[size_t(a->find_parameter("yangle"))];
  ASSERT_EQ(yangle.rotations.size(), 2u);
  EXPECT_EQ(a->joints[size_t(yangle.rotations[0].joint)].name, "neck");
  EXPECT_EQ(a->joints[size_t(yangle.rotations[1].joint)].name, "head");
  EXPECT_EQ(a->joints[size_t(a->find_joint("head"))].parent, a->find_joint("neck"));
  EXPECT_EQ(a->parameters[size_t(a->find_parameter("gazewidth"))].rotations.size(), 2u);  // both eye bones
  // jawOpen spans two meshes (head and teeth): one target.
  const auto jaw =
      std::find_if(a->targets.begin(), a->targets.end(), [](const MorphTarget& t) { return t.name == "jawOpen"; });
  ASSERT_NE(jaw, a->targets.end());
  std::set<std::string> surfaces;
  for (uint32_t v : jaw->vertices)
    for (const Surface& s : a->surfaces)
      if (v >= s.first_vertex && v < s.first_vertex + s.vertex_count) surfaces.insert(s.material.name);
  EXPECT_TRUE(surfaces.count("lower_teeth") && surfaces.count("skin")) << surfaces.size();
}

TEST(Avatar, ItMovesAsTheDefaultHeadInEachPoseItsShapesHold) {
  const auto a = avatar("avatar.glb");
  ASSERT_NE(a, nullptr);
  EXPECT_LT(worst_difference(*a, {}), 1e-4);
  // Each of these poses is one baked shape (or a bone) at full weight: the same vertices.
  for (const NamedValues& pose : std::vector<NamedValues>{{{"jawangle", 25}},
                                                          {{"smile", 1}},
                                                          {{"smile", -1}},
                                                          {{"lipwidth", -1}},
                                                          {{"eyelid", 0}},
                                                          {{"browinner", 1}},
                                                          {{"yangle", 30}, {"xangle", -12}, {"zangle", 8}},
                                                          {{"gazewidth", 0.6}, {"gazeheight", -0.5}}})
    EXPECT_LT(worst_difference(*a, pose), 2e-3) << pose.front().first;
}

// The speaker's face moves what the avatar's rig maps: its head bone, brow and lid shapes, eyes.
TEST(Avatar, TheSpeakersFaceMovesItsHeadBrowsEyesAndLids) {
  const auto a = avatar("avatar.glb");
  ASSERT_NE(a, nullptr);
  const SpeechInput input{"Is it far from here? No, it is just past the old bridge, on the left."};
  auto said = SpeechEngine::instance().synthesize(input);
  ASSERT_TRUE(said.ok()) << said.error().message;
  SpeechClip clip = spoken_clip(input, *said);
  Animation on, off;
  on.speech.push_back(clip);
  clip.behaviour.enabled = false;
  off.speech.push_back(clip);
  auto with = AnimationClip::compile(on, *a, default_parameters(*a), Light{});
  auto without = AnimationClip::compile(off, *a, default_parameters(*a), Light{});
  ASSERT_TRUE(with.ok() && without.ok());
  std::map<std::string, double> moved;
  double mesh_moved = 0;
  for (double f = 0; f < clip.end_frame(on.fps); f += 1.0) {
    const auto p = with->sample(f).parameters, q = without->sample(f).parameters;
    for (const char* name : {"eyebrow", "xangle", "yangle", "zangle", "eyelid", "gazewidth"})
      moved[name] =
          std::max(moved[name], std::abs(p[size_t(a->find_parameter(name))] - q[size_t(a->find_parameter(name))]));
    if (int(f) % 10 == 0) {
      auto mp = deform(*a, p), mq = deform(*a, q);
      ASSERT_TRUE(mp.ok() && mq.ok());
      for (size_t v = 0; v < mp->positions.size(); ++v)
        mesh_moved = std::max(mesh_moved, double(glm::length(mp->positions[v] - mq->positions[v])));
    }
  }
  for (const auto& [name, most] : moved)
    EXPECT_GT(most, name == std::string("eyebrow") || name == std::string("eyelid") || name == std::string("gazewidth")
                        ? 0.1
                        : 1.0)
        << name;
  EXPECT_GT(mesh_moved, 0.5) << "cm: the avatar's mesh follows its parameters";
}

TEST(Avatar, ItSpeaksThroughItsOwnVisemeShapes) {
  const auto a = avatar("avatar.glb");
  ASSERT_NE(a, nullptr);
  auto lipsync = LipSync::shared(*a);
  ASSERT_NE(lipsync, nullptr);
  const SpeechInput input{"Peter picked a pepper, and how are you?"};
  auto said = SpeechEngine::instance().synthesize(input);
  ASSERT_TRUE(said.ok()) << said.error().message;
  SpeechClip clip = spoken_clip(input, *said);
  clip.start_frame = 5;
  clip.behaviour.enabled = false;  // the mouth alone: the speaker's head and brows would move it too
  const ClipMouth mouth = lipsync->mouth(clip, 25);

  // Speech moves the 15 shapes' weights, not the mouth parameters (whose ARKit shapes would
  // move the mouth a second time); at every key the weights are a blend: in 0..1, summing to 1.
  const size_t first_shape = reference().parameters.size();
  ASSERT_EQ(mouth.tracks.size(), kVisemeShapes.size());
  for (size_t t = 0; t < mouth.tracks.size(); ++t) EXPECT_EQ(mouth.tracks[t].parameter, first_shape + t);
  const size_t keys = mouth.tracks.front().keys.size();
  ASSERT_GT(keys, 10u);
  for (size_t k = 0; k < keys; ++k) {
    double sum = 0;
    for (const MouthTrack& t : mouth.tracks) {
      EXPECT_GE(t.keys[k].value, 0.0);
      EXPECT_LE(t.keys[k].value, 1.0);
      sum += t.keys[k].value;
    }
    EXPECT_NEAR(sum, 1.0, 1e-9) << "key " << k;
  }

  // Where the lips close for a P, the PP shape holds alone: the default head's PP mouth exactly.
  const auto pp_track = mouth.tracks[size_t(
      std::find_if(kVisemeShapes.begin(), kVisemeShapes.end(), [](const VisemeShape& v) { return v.viseme == "PP"; }) -
      kVisemeShapes.begin())];
  const auto closed =
      std::find_if(pp_track.keys.begin(), pp_track.keys.end(), [](const Key& k) { return k.value == 1.0; });
  ASSERT_NE(closed, pp_track.keys.end()) << "no key holds PP alone";
  Animation animation;
  animation.speech.push_back(clip);
  auto compiled = AnimationClip::compile(animation, *a, default_parameters(*a), Light{});
  ASSERT_TRUE(compiled.ok()) << compiled.error().message;
  const SampledFrame at_p = compiled->sample(closed->frame);
  EXPECT_EQ(at_p.parameters[size_t(a->find_parameter("jawangle"))], 0.0);
  EXPECT_EQ(at_p.parameters[size_t(a->find_parameter("lippress"))], 0.0);
  const Expression* pp = lipsync->visemes().find("PP");
  ASSERT_NE(pp, nullptr);
  NamedValues pp_pose;
  for (size_t p = 0; p < reference().parameters.size(); ++p)
    if (pp->values[p] != reference().parameters[p].default_value)
      pp_pose.emplace_back(reference().parameters[p].name, pp->values[p]);
  const auto map = correspondence(*a);
  auto want = deform(reference(), test::with(reference(), pp_pose));
  auto got = deform(*a, at_p.parameters);
  double worst = 0;
  for (size_t v = 0; v < map.size(); ++v)
    worst = std::max(worst, double(glm::length(got->positions[map[v]] - want->positions[v])));
  EXPECT_LT(worst, 2e-3) << "cm";

  // Over the whole clip the avatar's mouth stays near the default head's, which speaks through
  // its parameters (a blend of shapes against a blend of poses; the jaw turns on the head).
  auto head_clip = AnimationClip::compile(animation, reference(), default_parameters(reference()), Light{});
  ASSERT_TRUE(head_clip.ok());
  auto rest = deform(reference(), default_parameters(reference()));
  double apart = 0, moved = 0;  // summed over every vertex of every frame
  for (double f = clip.start_frame; f <= clip.end_frame(25); f += 1) {
    auto avatar_mesh = deform(*a, compiled->sample(f).parameters);
    auto head_mesh = deform(reference(), head_clip->sample(f).parameters);
    for (size_t v = 0; v < map.size(); ++v) {
      apart += double(glm::length(avatar_mesh->positions[map[v]] - head_mesh->positions[v]));
      moved += double(glm::length(head_mesh->positions[v] - rest->positions[v]));
    }
  }
  // A silent avatar would be 1; measured 0.32 (the shapes blend linearly; the head's jaw dips
  // between vowels and its lips close ahead of a P).
  std::printf("avatar vs default head while speaking: %.3f of the head's motion\n", apart / moved);
  EXPECT_LT(apart / moved, 0.5);

  // And a face without them speaks through its parameters, as the default head does.
  const auto plain = LipSync::shared(reference());
  EXPECT_EQ(plain->mouth(clip, 25).tracks.front().parameter, size_t(reference().find_parameter("jawangle")));
}

TEST(Avatar, AFullBodyAvatarIsFramedByItsHead) {
  const auto head = avatar("avatar.glb"), body = avatar("avatar-body.glb");
  ASSERT_NE(head, nullptr);
  ASSERT_NE(body, nullptr);
  // The torso follows the still root: it is drawn, but the camera frames what the head carries.
  EXPECT_GT(body->bounds_max.y - body->bounds_min.y, 1.5f * (head->bounds_max.y - head->bounds_min.y));
  for (Framing f : kFramings) {
    const FramedRegion &a = body->framed(f), &b = head->framed(f);
    EXPECT_EQ(a.vertices.size(), b.vertices.size()) << framing_name(f);
    EXPECT_LT(glm::length(a.min - b.min) + glm::length(a.max - b.max), 1e-4f) << framing_name(f);
  }
  auto head_renderer = Renderer::create(head), body_renderer = Renderer::create(body);
  ASSERT_TRUE(head_renderer.ok() && body_renderer.ok());
  const glm::mat4 a = (*head_renderer)->view_projection(256, 256), b = (*body_renderer)->view_projection(256, 256);
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) EXPECT_NEAR(a[c][r], b[c][r], 1e-4) << c << "," << r;
  // The default head frames all but its still shirt, whose shoulders go on past the bottom edge.
  size_t still = 0;
  const int body_joint = reference().find_joint("body");
  for (uint32_t v = 0; v < reference().vertex_count(); ++v) {
    float weight = 0.0f;
    for (int k = 0; k < kInfluencesPerVertex; ++k)
      if (reference().joint_indices[v][k] == body_joint) weight += reference().joint_weights[v][k];
    still += weight > 0.5f;
  }
  EXPECT_GT(still, 0u);
  EXPECT_EQ(reference().framed(Framing::bust).vertices.size() + still, reference().vertex_count());
}

TEST(Avatar, QuantisedAndWebpAvatarsLoadTheSame) {
  const auto plain = avatar("avatar.glb");
  const auto quantised = avatar("avatar-quantized.glb");
  const auto webp = avatar("avatar-webp.glb");
  ASSERT_TRUE(plain && quantised && webp);
  // Positions as normalised shorts over the head's extent: within a ten-thousandth of it.
  const float extent = glm::length(plain->bounds_max - plain->bounds_min);
  for (size_t v = 0; v < plain->vertex_count(); ++v)
    ASSERT_LT(glm::length(quantised->rest_positions[v] - plain->rest_positions[v]), 1e-4f * extent) << v;
  EXPECT_LT(worst_difference(*quantised, {{"jawangle", 25}}), 1e-3 * extent);
  // WebP textures are written out as they came and render.
  bool webp_texture = false;
  for (const Surface& s : webp->surfaces) webp_texture = webp_texture || s.material.texture.extension() == ".webp";
  EXPECT_TRUE(webp_texture);
  auto renderer = Renderer::create(webp, ContextKind::osmesa);
  ASSERT_TRUE(renderer.ok()) << renderer.error().message;
  Scene scene;
  scene.mode = RenderMode::textured;
  auto image = (*renderer)->render_parameters(default_parameters(*webp), scene, 64, 64);
  ASSERT_TRUE(image.ok()) << image.error().message;
}

// Feeling in the text on an avatar: [happy] smiles through its rig, under the speech.
TEST(Avatar, ItWearsTheExpressionsItsTextChooses) {
  const auto a = avatar("avatar.glb");
  ASSERT_NE(a, nullptr);
  auto presets = ExpressionLibrary::load(default_expressions_path(), *a);
  ASSERT_TRUE(presets.ok()) << presets.error().message;
  const SpeechInput input{"[happy] We won the cup, and everyone sang."};
  auto said = SpeechEngine::instance().synthesize(input);
  ASSERT_TRUE(said.ok()) << said.error().message;
  SpeechClip clip = spoken_clip(input, *said);
  clip.behaviour.enabled = false;
  std::vector<UnknownMark> unknown;
  clip.expressions = expression_clip_marks(*said, expression_finder(*a, *presets), unknown);
  ASSERT_EQ(clip.expressions.size(), 1u);
  Animation felt, plain;
  felt.speech.push_back(clip);
  clip.expressions.clear();
  plain.speech.push_back(clip);
  auto with = AnimationClip::compile(felt, *a, default_parameters(*a), Light{});
  auto without = AnimationClip::compile(plain, *a, default_parameters(*a), Light{});
  ASSERT_TRUE(with.ok() && without.ok());
  const size_t smile = size_t(a->find_parameter("smile"));
  const double middle = 0.5 * clip.end_frame(felt.fps);
  const auto p = with->sample(middle).parameters, q = without->sample(middle).parameters;
  EXPECT_GT(p[smile] - q[smile], 0.5);
  auto mp = deform(*a, p), mq = deform(*a, q);
  ASSERT_TRUE(mp.ok() && mq.ok());
  double mesh_moved = 0;
  for (size_t v = 0; v < mp->positions.size(); ++v)
    mesh_moved = std::max(mesh_moved, double(glm::length(mp->positions[v] - mq->positions[v])));
  EXPECT_GT(mesh_moved, 0.2) << "cm: its smile shapes moved";
}

// The compressions glTF-Transform and other pipelines apply, decoded by their libraries.
TEST(Avatar, MeshoptAndDracoAvatarsLoadTheSame) {
  const auto plain = avatar("avatar.glb");
  const auto meshopt = avatar("avatar-meshopt.glb");
  const auto draco = avatar("avatar-draco.glb");
  ASSERT_TRUE(plain && meshopt && draco);
  const float extent = glm::length(plain->bounds_max - plain->bounds_min);
  ASSERT_EQ(meshopt->vertex_count(), plain->vertex_count());
  ASSERT_EQ(draco->vertex_count(), plain->vertex_count());
  EXPECT_EQ(meshopt->rest_positions, plain->rest_positions);  // meshopt is lossless
  // meshopt's index codec may rotate a triangle's corners (keeping its winding); Draco's
  // sequential method keeps them all.
  auto rotated = [](std::vector<uint32_t> indices) {
    for (size_t t = 0; t + 2 < indices.size(); t += 3)
      while (indices[t] > indices[t + 1] || indices[t] > indices[t + 2])
        std::rotate(indices.begin() + long(t), indices.begin() + long(t) + 1, indices.begin() + long(t) + 3);
    return indices;
  };
  EXPECT_EQ(rotated(meshopt->indices), rotated(plain->indices));
  EXPECT_EQ(draco->indices, plain->indices);
  for (size_t v = 0; v < plain->vertex_count(); ++v)
    ASSERT_LT(glm::length(draco->rest_positions[v] - plain->rest_positions[v]), 1e-4f * extent) << v;  // 16-bit
  EXPECT_EQ(draco->joint_indices, plain->joint_indices);
  for (const auto& a : {meshopt, draco}) {
    EXPECT_LT(worst_difference(*a, {{"jawangle", 25}}), 1e-3 * extent);
    EXPECT_LT(worst_difference(*a, {{"yangle", 30}}), 1e-3 * extent);
  }
}

// A VRM 1.0 avatar names its shapes its own way: the expressions and the humanoid table say
// what they are.
TEST(Avatar, VrmExpressionsAndHumanoidBonesDriveAVrm) {
  static const std::filesystem::path dir = [] {
    auto d = test::temporary_directory("tiny-avatars");
    EXPECT_EQ(std::system((std::string(MIEN_TEST_MAKE_AVATAR) + " --tiny " + d.string()).c_str()), 0);
    return d;
  }();
  auto vrm = load_avatar(bytes_of(dir / "tiny-vrm.glb"), reference(), "vrm", dir / "textures");
  ASSERT_TRUE(vrm.ok()) << vrm.error().message;
  const FaceModel& m = **vrm;
  EXPECT_GE(m.find_joint("head"), 0);
  EXPECT_GE(m.find_joint("eye_l"), 0);
  auto moved = [&](const NamedValues& pose, size_t vertex) {
    auto rest = deform(m, default_parameters(m));
    ParameterValues values = default_parameters(m);
    for (const auto& [name, value] : pose) values[size_t(m.find_parameter(name))] = value;
    auto posed = deform(m, values);
    return posed->positions[vertex] - rest->positions[vertex];
  };
  EXPECT_NEAR(moved({{"jawangle", 25}}, 0).y, -0.5f, 1e-6f);  // vrm:aa, bound to Fcl_MTH_A
  EXPECT_NEAR(moved({{"eyelid", 0}}, 3).y, -0.3f, 1e-6f);     // vrm:blink, bound to Fcl_EYE_Close
  EXPECT_GT(glm::length(moved({{"yangle", 30}}, 0)), 0.1f);   // the humanoid head turns
  // With no neck bone the head takes the whole turn: the neck's share folds into its driver.
  const Parameter& yangle = m.parameters[size_t(m.find_parameter("yangle"))];
  ASSERT_EQ(yangle.rotations.size(), 1u);
  EXPECT_EQ(m.joints[size_t(yangle.rotations[0].joint)].name, "head");
  EXPECT_NEAR(yangle.rotations[0].degrees_per_unit, 1.0, 1e-12);
  // The compressed tetrahedra load as the plain one.
  for (const char* file : {"tiny.glb", "tiny-meshopt.glb", "tiny-draco.glb"}) {
    auto loaded = load_avatar(bytes_of(dir / file), reference(), file, dir / "textures");
    ASSERT_TRUE(loaded.ok()) << file << ": " << loaded.error().message;
    EXPECT_EQ((*loaded)->vertex_count(), 4u) << file;
  }
}

TEST(Avatar, AnAvatarExportsAsGlbAgain) {
  const auto a = avatar("avatar.glb");
  ASSERT_NE(a, nullptr);
  Animation animation;
  animation.keyframes = {{0, "", {{"jawangle", 0}}, {}}, {10, "", {{"jawangle", 20}}, {}}};
  auto file = export_glb(*a, animation, default_parameters(*a));
  ASSERT_TRUE(file.ok()) << file.error().message;
  EXPECT_EQ(std::string(file->bytes.begin(), file->bytes.begin() + 4), "glTF");
}

// Arms the file leaves raised (T-pose, A-pose) hang at the sides, 12° out from straight down:
// each upper arm turned about its shoulder, said in the model's rest_pose. The file's own rest is
// kept, and a glb export gives it only when asked. Arms already down are left as they are.
TEST(Avatar, RaisedArmsHangRelaxedAndTheFilesOwnRestIsKeptForExport) {
  const auto body = avatar("avatar-body.glb");
  ASSERT_NE(body, nullptr);
  EXPECT_TRUE(body->rest_pose.empty()) << "no arms, nothing turned";
  EXPECT_TRUE(body->file_rest_positions.empty());
  // The arm boxes' vertices: the skin-coloured surface the arms are.
  const auto arm_vertices = [](const FaceModel& m) {
    const Surface& s = m.surfaces[size_t(m.find_surface("Wolf3D_Body"))];
    return std::pair{s.first_vertex, s.first_vertex + s.vertex_count};
  };
  for (const auto& [file, raised] : {std::pair{"avatar-tpose.glb", 90.0f}, std::pair{"avatar-apose.glb", 45.0f}}) {
    SCOPED_TRACE(file);
    const auto a = avatar(file);
    ASSERT_NE(a, nullptr);
    ASSERT_EQ(a->rest_pose.size(), 2u);
    for (const RestRotation& r : a->rest_pose) {
      EXPECT_TRUE(r.bone == "LeftArm" || r.bone == "RightArm") << r.bone;
      EXPECT_NEAR(r.from_vertical, raised, 0.5f);
      EXPECT_NEAR(r.to_vertical, 12.0f, 1e-4f);
      EXPECT_NEAR(r.degrees, raised - 12.0f, 0.5f);
    }
    ASSERT_GE(a->find_surface("Wolf3D_Body"), 0);
    const auto [first, end] = arm_vertices(*a);
    // Hanging: the hands low, every arm vertex within 31 cm of the middle (shoulders at 15, the
    // 52 cm arm 12° out, 4 cm thick); in the file they reach 71 cm out, or 56 cm down and out.
    float lowest = INFINITY, widest = 0.0f, file_widest = 0.0f;
    for (uint32_t v = first; v < end; ++v) {
      lowest = std::min(lowest, a->rest_positions[v].y);
      widest = std::max(widest, std::abs(a->rest_positions[v].x));
      file_widest = std::max(file_widest, std::abs(a->file_rest_positions[v].x));
    }
    EXPECT_LT(widest, 31.0f);
    EXPECT_GT(file_widest, 40.0f);
    EXPECT_LT(lowest, a->joints[size_t(a->find_joint("head"))].pivot.y - 55.0f) << "the hands hang low";
    // The face is the file's: only the arms moved.
    ASSERT_EQ(a->file_rest_positions.size(), a->vertex_count());
    for (uint32_t v = 0; v < a->vertex_count(); ++v)
      if (v < first || v >= end) {
        ASSERT_EQ(a->rest_positions[v], a->file_rest_positions[v]) << v;
      }
    // glb: the relaxed rest by default, the file's when asked.
    const auto widest_exported = [&](bool file_rest_pose) {
      GlbOptions options;
      options.file_rest_pose = file_rest_pose;
      auto glb = export_glb(*a, Animation{}, default_parameters(*a), options);
      EXPECT_TRUE(glb.ok());
      tinygltf::TinyGLTF loader;
      tinygltf::Model gltf;
      std::string error, warning;
      loader.SetImageLoader([](tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*,
                               int, void*) { return true; },
                            nullptr);
      EXPECT_TRUE(loader.LoadBinaryFromMemory(&gltf, &error, &warning, glb->bytes.data(), unsigned(glb->bytes.size())));
      double most = 0.0;
      for (const auto& mesh : gltf.meshes)
        for (const auto& primitive : mesh.primitives) {
          const auto& accessor = gltf.accessors[size_t(primitive.attributes.at("POSITION"))];
          most = std::max({most, std::abs(accessor.minValues[0]), std::abs(accessor.maxValues[0])});
        }
      return most;
    };
    EXPECT_LT(widest_exported(false), 31.0);
    EXPECT_GT(widest_exported(true), 40.0);
  }
}

Error load_error_of(std::vector<uint8_t> bytes) {
  auto loaded = load_avatar(bytes, reference(), "bad", test::temporary_directory("bad-avatar"));
  EXPECT_FALSE(loaded.ok());
  return loaded.ok() ? Error{""} : loaded.error();
}

// An avatar's vertex colours (glTF COLOR_0, which multiplies the base colour) come in with it: here
// COLOR_0 made to read the normals' accessor, whose components the reader clamps to 0..1; one
// that is not VEC3 or VEC4 is refused with its reason.
TEST(Avatar, ItsVertexColoursComeInClampedAndABadOneIsRefused) {
  const std::string glb(
      std::istreambuf_iterator<char>(std::ifstream(avatars() / "avatar.glb", std::ios::binary).rdbuf()),
      std::istreambuf_iterator<char>());
  auto with_color = [&](const char* from) {
    const std::string edited = test::edited_glb(glb, [&](nlohmann::json& g) {
      for (auto& mesh : g["meshes"])
        for (auto& primitive : mesh["primitives"])
          if (primitive["attributes"].contains(from))
            primitive["attributes"]["COLOR_0"] = primitive["attributes"][from];
    });
    return std::vector<uint8_t>(edited.begin(), edited.end());
  };
  auto loaded = load_avatar(with_color("NORMAL"), reference(), "coloured", test::temporary_directory("coloured"));
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  const FaceModel& m = **loaded;
  ASSERT_EQ(m.vertex_colors.size(), m.vertex_count());
  bool some_clamped = false;
  for (const glm::vec3& c : m.vertex_colors) {
    EXPECT_GE(glm::min(c.x, glm::min(c.y, c.z)), 0.0f);
    EXPECT_LE(glm::max(c.x, glm::max(c.y, c.z)), 1.0f);
    some_clamped |= c.x == 0.0f || c.y == 0.0f || c.z == 0.0f;
  }
  EXPECT_TRUE(some_clamped) << "normals pointing down −x, −y or −z clamp to 0";
  EXPECT_TRUE(avatar("avatar.glb")->vertex_colors.empty()) << "none without COLOR_0";
  const Error bad = load_error_of(with_color("TEXCOORD_0"));
  EXPECT_NE(bad.message.find("COLOR_0 must be VEC3 or VEC4"), std::string::npos) << bad.message;
}

TEST(Avatar, BadFilesGetTheirReason) {
  EXPECT_NE(load_error_of({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13}).message.find("not a binary glTF"),
            std::string::npos);
  std::vector<uint8_t> glb = bytes_of(avatars() / "avatar.glb");
  glb.resize(glb.size() / 2);
  const Error cut = load_error_of(glb);
  EXPECT_EQ(cut.code, ErrorCode::invalid_input);
  EXPECT_FALSE(cut.message.empty());
  AvatarLimits small;
  small.max_bytes = 1000;
  auto too_big =
      load_avatar(bytes_of(avatars() / "avatar.glb"), reference(), "big", test::temporary_directory("big"), small);
  ASSERT_FALSE(too_big.ok());
  EXPECT_NE(too_big.error().message.find("more than the 1000"), std::string::npos);

  // A mesh whose names mean nothing to the rig: what was looked for, and what was found.
  tinygltf::Model gltf;
  gltf.asset.version = "2.0";
  const float positions[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const float delta[9] = {0, 0, 1, 0, 0, 1, 0, 0, 1};
  tinygltf::Buffer buffer;
  buffer.data.resize(72);
  std::memcpy(buffer.data.data(), positions, 36);
  std::memcpy(buffer.data.data() + 36, delta, 36);
  gltf.buffers.push_back(buffer);
  for (int i = 0; i < 2; ++i) {
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = size_t(36 * i);
    view.byteLength = 36;
    gltf.bufferViews.push_back(view);
    tinygltf::Accessor accessor;
    accessor.bufferView = i;
    accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    accessor.type = TINYGLTF_TYPE_VEC3;
    accessor.count = 3;
    accessor.minValues = {0, 0, 0};
    accessor.maxValues = {1, 1, 1};
    gltf.accessors.push_back(accessor);
  }
  tinygltf::Primitive primitive;
  primitive.attributes["POSITION"] = 0;
  primitive.targets.push_back({{"POSITION", 1}});
  tinygltf::Mesh mesh;
  mesh.primitives.push_back(primitive);
  mesh.extras = tinygltf::Value(tinygltf::Value::Object{
      {"targetNames", tinygltf::Value(tinygltf::Value::Array{tinygltf::Value(std::string("Key 1"))})}});
  gltf.meshes.push_back(mesh);
  tinygltf::Node node;
  node.name = "Cube";
  node.mesh = 0;
  gltf.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes = {0};
  gltf.scenes.push_back(scene);
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  ASSERT_TRUE(writer.WriteGltfSceneToStream(&gltf, out, false, true));
  const std::string text = out.str();
  const Error unknown = load_error_of({text.begin(), text.end()});
  EXPECT_NE(unknown.message.find("looked for ARKit's 52 blendshape names"), std::string::npos) << unknown.message;
  EXPECT_NE(unknown.message.find("Key 1"), std::string::npos) << unknown.message;
  EXPECT_EQ(unknown.code, ErrorCode::invalid_input);

  gltf.extensionsRequired = {"KHR_gaussian_splatting"};
  gltf.extensionsUsed = {"KHR_gaussian_splatting"};
  std::ostringstream compressed;
  ASSERT_TRUE(writer.WriteGltfSceneToStream(&gltf, compressed, false, true));
  const std::string c = compressed.str();
  EXPECT_NE(load_error_of({c.begin(), c.end()}).message.find("requires the extension KHR_gaussian_splatting"),
            std::string::npos);
}

}  // namespace
}  // namespace mien
