// A speaker's face: what the brows, head, eyes and lids do while a clip speaks, made from the
// clip's own prosody (mien/speech/prosody.hpp; docs/speech.md, "A speaker's face"):
//   brows   rise on pitch accents and on questions (Cavé et al. 1996; Graf et al. 2002)
//   head    nods on stressed syllables, scaled by their loudness, and dips at phrase ends; turns
//           and tilts to a new pose each phrase (Munhall et al. 2004; Busso et al. 2007); rests
//           when the clip is silent for more than a second
//   gaze    leaves the listener as an utterance begins and is back before it ends (Kendon 1967;
//           Argyle & Cook 1976)
//   blinks  at pauses and phrase breaks, at a talking rate (Bentivoglio et al. 1997)
// A layer like idle life: seeded, scaled by an amount, off per clip or per animation, and it
// leaves alone every parameter the animation keys. It adds to the curves after speech and before
// idle life, which leaves blinks and gaze to it while it leads.
#pragma once

#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "mien/model/face_model.hpp"
#include "mien/speech/speech.hpp"

namespace mien {

// The sizes and timings the layer uses; docs/speech.md says where each comes from.
namespace behaviour {
inline constexpr double kRate = 100.0;  // the layer's motion is tabled this many times a second
// The table's bounds (about 2.8 KB a second): a clip moves the face for its first
// kMaxClipSeconds (a recording's longest; text is shorter), and an animation's clips for
// kMaxSeconds in all; later clips of a longer one say their words with the mouth alone.
inline constexpr double kMaxClipSeconds = 600.0, kMaxSeconds = 3600.0;
// Brows (eyebrow units: 1 is the face's highest raise): an accent raises them by kBrowAccent
// plus kBrowStrength times its strength, a question by kBrowQuestion; at most one raise starts
// per kBrowMinGap seconds (the stronger accent wins).
inline constexpr double kBrowAccent = 0.2, kBrowStrength = 0.35, kBrowQuestion = 0.45, kBrowMinGap = 0.7;
inline constexpr double kBrowAttack = 0.12, kBrowHold = 0.2, kBrowRelease = 0.35;  // seconds
// Nods (degrees down): on each stressed syllable kNod plus kNodLoudness times its loudness
// (0..1); at a phrase's end kPhraseNod. Each starts kNodLead before its syllable.
inline constexpr double kNod = 1.5, kNodLoudness = 3.5, kPhraseNod = 3.0;
inline constexpr double kNodLead = 0.08, kNodAttack = 0.15, kNodRelease = 0.35, kPhraseNodRelease = 0.6;
// Each phrase turns and tilts the head to a pose of its own: normal about straight ahead with
// these spreads (degrees), within the limits, reached over kPoseChange seconds.
inline constexpr double kPhraseYaw = 3.5, kPhraseRoll = 2.5, kPhrasePitch = 1.5;
inline constexpr double kYawLimit = 9.0, kRollLimit = 6.0, kPitchLimit = 4.0, kPoseChange = 0.5;
// Silences longer than kUtteranceGap part utterances: the head comes to rest within
// kRestAfter of one beginning and is up again kWakeBefore its end.
inline constexpr double kUtteranceGap = 1.0, kRestAfter = 0.5, kWakeBefore = 0.3;
// Gaze: at kGazeAwayShare of utterances it leaves within kGazeLeaveBy of the start, by this many
// degrees (sideways, and a little up), for kGazeAwayMin..kGazeAwayMax seconds, and is back
// kGazeBackBefore the end.
inline constexpr double kGazeAwayShare = 0.8, kGazeLeaveBy = 0.25;
inline constexpr double kGazeAwayWidthMin = 7.0, kGazeAwayWidthMax = 12.0, kGazeAwayHeightMax = 4.0;
inline constexpr double kGazeAwayMin = 0.8, kGazeAwayMax = 2.2, kGazeBackBefore = 0.3;
inline constexpr double kMinUtteranceForGaze = 0.8;  // seconds: a shorter one keeps the gaze
// Blinks: at each phrase break (kBlinkAfterBreak into it) and as each utterance begins
// (kBlinkBeforeStart ahead of it), then more in the longest stretches until the clip blinks
// kBlinksPerMinute while it speaks; never two within kMinBlinkGap.
inline constexpr double kBlinksPerMinute = 26.0, kBlinkAfterBreak = 0.05, kBlinkBeforeStart = 0.1;
inline constexpr double kMinBlinkGap = 1.0;
}  // namespace behaviour

// What one clip's behaviour becomes, given the animation's settings: on when both are, the
// amounts multiplied, the seeds and the clip's id mixed.
BehaviourSettings effective_behaviour(const BehaviourSettings& clip, const BehaviourSettings& animation,
                                      std::string_view clip_id);

class BehaviourLayer {
 public:
  BehaviourLayer() = default;
  // For `clips` (their start frames at `fps`), with `animation` the animation's own settings.
  // `keyed[p]` says which parameters the animation's keys hold: the layer leaves those alone.
  static BehaviourLayer build(const FaceModel& model, std::span<const SpeechClip> clips,
                              const BehaviourSettings& animation, double fps, const std::vector<bool>& keyed);

  bool active() const { return !clips_.empty(); }
  bool drives(size_t parameter) const;
  // Adds the layer's motion at `frame` to `values` (one per parameter), clamped to the
  // parameters' ranges. Allocates nothing.
  void apply(double frame, std::span<double> values) const;
  // The seconds (start, end) where the layer leads blinks and gaze.
  std::vector<std::pair<double, double>> spans() const;

  // What the layer decided, for tests and plots: blink starts, brow raise onsets, nod onsets,
  // gaze-away spans, in seconds of the animation.
  struct Decisions {
    std::vector<double> blinks, brow_raises, nods;
    std::vector<std::pair<double, double>> gaze_away;
  };
  const Decisions& decisions() const { return decisions_; }

  enum Channel { brow, pitch, yaw, roll, gaze_width, gaze_height, blink, kChannels };

 private:
  struct Clip {
    double start = 0.0, seconds = 0.0;  // where its table starts, and how long it runs
    std::vector<float> table;           // kChannels values per 1 / kRate seconds
  };
  double fps_ = 25.0;
  std::vector<Clip> clips_;  // in time order
  int parameter_[kChannels] = {-1, -1, -1, -1, -1, -1, -1};
  std::vector<double> min_, max_;
  Decisions decisions_;
};

}  // namespace mien
