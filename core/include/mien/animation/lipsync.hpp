// From timed phonemes to a moving mouth (docs/speech.md):
//   phonemes → visemes      PhonemeVisemeTable (core/data/phoneme-visemes.json)
//   visemes → mouth keys    co-articulation by dominance (core/data/visemes.json)
//   keys → the speech layer over an animation's own keys (SpeechLayer, used by AnimationClip)
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "mien/animation/interpolation.hpp"
#include "mien/base/error.hpp"
#include "mien/model/expressions.hpp"
#include "mien/model/face_model.hpp"
#include "mien/speech/speech.hpp"
#include "mien/speech/visemes.hpp"

namespace mien {

// One viseme as it sounds: seconds from the start of the utterance.
struct VisemeSpan {
  std::string viseme;
  std::string phoneme;  // the phoneme it came from ("" for a pause)
  double start = 0.0;
  double end = 0.0;
  double last_start = 0.0;  // where the last of its phonemes starts (a span may hold several)
};

enum class LayerMode { override_value, add_offset };

// Keys of one mouth parameter in one clip, in animation frames.
struct MouthTrack {
  size_t parameter = 0;
  LayerMode mode = LayerMode::override_value;
  std::vector<Key> keys;
};

struct ClipMouth {
  double start_frame = 0.0, end_frame = 0.0;
  std::vector<VisemeSpan> visemes;
  std::vector<MouthTrack> tracks;
  std::vector<std::string> unknown_symbols;
};

// The face's speech rig: its visemes, how each mouth parameter layers, the dominance model and
// the phoneme table. Immutable, shared by every session and thread.
class LipSync {
 public:
  static Result<std::shared_ptr<const LipSync>> load(const FaceModel& model, const std::filesystem::path& data_dir);
  // The default data's rig for `model`, loaded on first use and kept with the model (freed with
  // it: FaceModel::derived); null when the model lacks the speech parameters.
  static std::shared_ptr<const LipSync> shared(const FaceModel& model);

  const ExpressionLibrary& visemes() const { return visemes_; }
  const PhonemeVisemeTable& table() const { return table_; }

  std::vector<VisemeSpan> viseme_spans(const std::vector<TimedPhoneme>& phonemes,
                                       std::vector<std::string>* unknown = nullptr) const;
  // The co-articulated mouth for `clip` at `fps`.
  ClipMouth mouth(const SpeechClip& clip, double fps) const;

  struct Dominance {
    double alpha = 0.5;
    std::vector<bool> owns;  // per model parameter
    bool closure = false;
  };

 private:
  const FaceModel* model_ = nullptr;
  ExpressionLibrary visemes_;
  // What speech blends, per viseme: its parameter values; on a face with its own viseme shapes,
  // each viseme's shape parameter at 1 and the others at 0 instead.
  std::vector<ParameterValues> targets_;
  PhonemeVisemeTable table_;
  std::vector<size_t> layered_;       // the parameters speech moves
  std::vector<LayerMode> modes_;      // per layered parameter
  std::vector<Dominance> dominance_;  // per viseme, library order
  int jaw_ = -1;                      // jawangle, which dips between vowels
  double spread_ = 0.04;
  double own_factor_ = 4.0;
};

// The 15 visemes of the Oculus/Meta set (core/data/visemes.json) and the shapes Ready Player Me
// and TalkingHead avatars carry for them, viseme_sil … viseme_U. A face with a parameter of each
// shape's name (an avatar's, mien/io/avatar.hpp) speaks through those shapes.
struct VisemeShape {
  std::string_view viseme;  // as visemes.json names it
  std::string_view shape;   // the morph target's (and its parameter's) name
};
inline constexpr std::array<VisemeShape, 15> kVisemeShapes = {{{"sil", "viseme_sil"},
                                                               {"PP", "viseme_PP"},
                                                               {"FF", "viseme_FF"},
                                                               {"TH", "viseme_TH"},
                                                               {"DD", "viseme_DD"},
                                                               {"kk", "viseme_kk"},
                                                               {"CH", "viseme_CH"},
                                                               {"SS", "viseme_SS"},
                                                               {"nn", "viseme_nn"},
                                                               {"RR", "viseme_RR"},
                                                               {"aa", "viseme_aa"},
                                                               {"E", "viseme_E"},
                                                               {"ih", "viseme_I"},
                                                               {"oh", "viseme_O"},
                                                               {"ou", "viseme_U"}}};

// Seconds a clip's layer takes to fade in before its start and out after its end.
inline constexpr double kSpeechFadeSeconds = 0.1;

// Every clip's mouth over an animation; samples into a frame's parameters (the layer rule).
class SpeechLayer {
 public:
  SpeechLayer() = default;
  SpeechLayer(std::vector<ClipMouth> clips, double fps, const FaceModel& model);

  bool empty() const { return clips_.empty(); }
  // Combines the layer into `parameters` (the animation's own values at `frame`), clamped.
  void apply(double frame, std::span<double> parameters) const;
  const std::vector<ClipMouth>& clips() const { return clips_; }

 private:
  // A clip compiled for sampling: every track's keys share their frames (one search serves
  // them all), with each track's monotone slopes precomputed.
  struct CompiledTrack {
    size_t parameter;
    LayerMode mode;
    std::vector<Key> keys;
    std::vector<double> slopes;
  };
  struct CompiledClip {
    double start_frame, end_frame;
    std::vector<double> frames;
    std::vector<CompiledTrack> tracks;
  };
  std::vector<ClipMouth> clips_;  // in time order, never overlapping
  std::vector<CompiledClip> compiled_;
  std::vector<double> min_, max_;
  std::vector<double> rest_;  // sil's values
  double fade_frames_ = 0.0;
};

}  // namespace mien
