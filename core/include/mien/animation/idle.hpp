// Idle life: what makes a face look alive when nothing else moves it (docs/animation.md, "Idle
// life"). Blinks at the rate and with the durations people blink, the eyes jumping between
// fixations, a slight drift of the head, and breathing. Deterministic for a seed, and a layer
// over the animation's curves: it leaves alone every parameter the animation keys (the user's
// keys win) and the mouth (speech's), and only ever adds to what the curves give.
#pragma once

#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "mien/model/face_model.hpp"

namespace mien {

struct IdleSettings {
  bool enabled = false;
  uint32_t seed = 0;
  // Scales the sizes of the eye, head and breathing motions (0 still, 1 the published numbers,
  // 2 twice them); blinks always close the lids fully, at the same rate.
  double amount = 1.0;

  bool operator==(const IdleSettings&) const = default;
};
inline constexpr double kMaxIdleAmount = 2.0;

// The numbers the layer draws from; docs/animation.md cites where each comes from.
namespace idle {
// Blinks per minute at rest and while speaking (Bentivoglio et al. 1997: 17 and 26 means of 150
// adults). Intervals between blinks are log-normal about the rate's mean, this spread in ln,
// never shorter than kMinBlinkInterval.
inline constexpr double kBlinksPerMinute = 17.0;
inline constexpr double kBlinksPerMinuteSpeaking = 26.0;
inline constexpr double kBlinkIntervalSpread = 0.5;
inline constexpr double kMinBlinkInterval = 0.8;  // seconds
// A blink's duration, from the lid's first fall to open again: log-normal about this median, in
// 100..400 ms (Harvard BioNumbers; Stern, Walrath and Goldstein 1984). The lid falls in the first
// kBlinkClosingShare of it and rises, slower, in the rest (Evinger et al. 1991).
inline constexpr double kBlinkMedian = 0.2, kBlinkSpread = 0.25, kMinBlink = 0.1, kMaxBlink = 0.4;
inline constexpr double kBlinkClosingShare = 0.35;
// Fixations: how long the eyes hold a point (log-normal about this median, within the bounds),
// and where they go: about the resting gaze, normal with these spreads in degrees, clipped to the
// bounds; every kReturnHome-th fixation (on average) goes back to it.
inline constexpr double kFixationMedian = 1.1, kFixationSpread = 0.5, kMinFixation = 0.3, kMaxFixation = 4.0;
inline constexpr double kGazeSpreadWidth = 4.0, kGazeSpreadHeight = 2.5;  // degrees
inline constexpr double kGazeLimitWidth = 8.0, kGazeLimitHeight = 5.0;    // degrees
inline constexpr double kReturnHome = 3.0;
// A saccade's duration from its amplitude, the "main sequence" (Carpenter 1988): 21 ms + 2.2 ms
// per degree.
inline constexpr double kSaccadeBase = 0.021, kSaccadePerDegree = 0.0022;
// The head's drift: at most these many degrees about each axis, as three slow sines each.
inline constexpr double kHeadDriftYaw = 1.5, kHeadDriftPitch = 1.0, kHeadDriftRoll = 0.8;
inline constexpr double kHeadDriftShortest = 4.0, kHeadDriftLongest = 13.0;  // seconds per cycle
// Breathing: breaths per minute at rest (adults breathe 12 to 20 times a minute), each raising
// the head by this many degrees at most.
inline constexpr double kBreathsPerMinute = 15.0;
inline constexpr double kBreathPitch = 0.4;
// Gaze parameters' degrees per unit when the model says none (the default head's).
inline constexpr double kGazeWidthDegrees = 28.0, kGazeHeightDegrees = 20.0;
// Events are drawn this far ahead of the clip's end (seconds), at least kMinHorizon; later
// frames repeat them.
inline constexpr double kHorizonPastEnd = 60.0, kMinHorizon = 600.0;
}  // namespace idle

struct IdleBlink {
  double start = 0.0;     // seconds
  double duration = 0.0;  // seconds
};

class IdleLayer {
 public:
  IdleLayer() = default;
  // For `model`, sampled at `fps`, with events drawn up to `end_seconds` (see kHorizonPastEnd).
  // `keyed[p]` says which parameters the animation's keys hold: those the layer leaves alone.
  // `speaking` lists the seconds that speech covers, (start, end): blinks come faster there.
  // `led` lists those where a speaker's behaviour (mien/animation/behaviour.hpp) blinks and
  // moves the eyes: idle life leaves both to it there.
  static IdleLayer build(const FaceModel& model, const IdleSettings& settings, double fps, double end_seconds,
                         const std::vector<bool>& keyed, const std::vector<std::pair<double, double>>& speaking,
                         const std::vector<std::pair<double, double>>& led = {});

  bool active() const { return active_; }
  // Whether the layer moves this parameter.
  bool drives(size_t parameter) const;
  // Adds the idle motion at `frame` to the curves' `values` (one per parameter), clamped to the
  // parameters' ranges. Allocates nothing.
  void apply(double frame, std::span<double> values) const;

  const std::vector<IdleBlink>& blinks() const { return blinks_; }
  double horizon() const { return horizon_; }  // seconds

 private:
  struct Fixation {
    double start = 0.0;                // seconds: when the saccade to it begins
    double saccade = 0.0;              // seconds it takes
    double width = 0.0, height = 0.0;  // offset from the resting gaze, in parameter units
  };
  struct Sine {
    double amplitude = 0.0, frequency = 0.0, phase = 0.0;  // degrees, Hz, radians
  };
  bool active_ = false;
  double fps_ = 25.0, horizon_ = 0.0, amount_ = 1.0;
  int eyelid_ = -1, gaze_width_ = -1, gaze_height_ = -1;
  int head_[3] = {-1, -1, -1};  // xangle, yangle, zangle
  std::vector<IdleBlink> blinks_;
  std::vector<Fixation> fixations_;
  std::vector<Sine> head_sines_[3];
  double breath_phase_ = 0.0;
  std::vector<double> min_, max_;
};

}  // namespace mien
