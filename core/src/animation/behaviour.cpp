#include "mien/animation/behaviour.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

#include "animation/draws.hpp"
#include "mien/animation/idle.hpp"
#include "mien/speech/prosody.hpp"

namespace mien {

using motion::Draws;
using motion::ease;
namespace b = behaviour;

namespace {

constexpr double kTail = 1.0;  // seconds tabled past a clip's end: releases, the gaze's return

// A shape in time over one channel: 0 before `start`, up to `peak` over `attack`, held until
// `hold_until`, back to 0 over `release`.
struct Pulse {
  double start, attack, hold_until, release, peak;
  double at(double t) const {
    if (t <= start) return 0.0;
    if (t < start + attack) return peak * ease((t - start) / attack);
    const double top = std::max(hold_until, start + attack);
    if (t <= top) return peak;
    return peak * (1.0 - ease((t - top) / release));
  }
  double end() const { return std::max(hold_until, start + attack) + release; }
};

struct Span {
  double start, end;
};

uint32_t mix(uint32_t seed, std::string_view id) {
  uint32_t h = 2166136261u ^ seed;
  for (char c : id) h = (h ^ uint8_t(c)) * 16777619u;
  return h;
}

}  // namespace

BehaviourSettings effective_behaviour(const BehaviourSettings& clip, const BehaviourSettings& animation,
                                      std::string_view clip_id) {
  BehaviourSettings out;
  out.enabled = clip.enabled && animation.enabled;
  out.amount = std::clamp(clip.amount * animation.amount, 0.0, kMaxBehaviourAmount);
  out.seed = mix(clip.seed * 0x9E3779B9u + animation.seed, clip_id);
  return out;
}

BehaviourLayer BehaviourLayer::build(const FaceModel& model, std::span<const SpeechClip> clips,
                                     const BehaviourSettings& animation, double fps, const std::vector<bool>& keyed) {
  BehaviourLayer layer;
  layer.fps_ = fps;
  auto free_parameter = [&](const char* name) {
    const int p = model.find_parameter(name);
    return p >= 0 && !(size_t(p) < keyed.size() && keyed[size_t(p)]) ? p : -1;
  };
  const char* names[kChannels] = {"eyebrow", "xangle", "yangle", "zangle", "gazewidth", "gazeheight", "eyelid"};
  for (int c = 0; c < kChannels; ++c) layer.parameter_[c] = free_parameter(names[c]);
  for (const Parameter& p : model.parameters) {
    layer.min_.push_back(p.min);
    layer.max_.push_back(p.max);
  }
  const double width_units = motion::degrees_per_unit(model, layer.parameter_[gaze_width], idle::kGazeWidthDegrees);
  const double height_units = motion::degrees_per_unit(model, layer.parameter_[gaze_height], idle::kGazeHeightDegrees);

  double tabled = 0.0;  // seconds of table so far
  for (const SpeechClip& clip : clips) {
    const BehaviourSettings settings = effective_behaviour(clip.behaviour, animation, clip.id);
    if (!settings.enabled || clip.duration <= 0.0) continue;
    const double length = std::min(clip.duration, b::kMaxClipSeconds);
    if (tabled + length + kTail > b::kMaxSeconds) break;
    tabled += length + kTail;
    const double amount = settings.amount;
    const double offset = clip.start_frame / fps;  // the clip's 0 in the animation's seconds
    // The clip's prosody; an older clip without it gets what its phonemes alone tell.
    std::vector<ProsodyEvent> events = clip.prosody;
    if (events.empty()) {
      ProsodySource source;
      source.phonemes = clip.phonemes;
      source.duration = clip.duration;
      events = find_prosody(source);
    }
    auto of_kind = [&](ProsodyKind kind) {
      std::vector<ProsodyEvent> out;
      for (const ProsodyEvent& e : events)
        if (e.kind == kind) out.push_back(e);
      return out;
    };
    const auto stresses = of_kind(ProsodyKind::stress), accents = of_kind(ProsodyKind::accent),
               phrases = of_kind(ProsodyKind::phrase), questions = of_kind(ProsodyKind::question);
    // Where the voice sounds: from the first phoneme that is not a pause to the phrase breaks.
    double first = clip.duration;
    for (const TimedPhoneme& p : clip.phonemes)
      if (!p.symbol.empty() && p.viseme != "sil") {
        first = p.start;
        break;
      }
    if (first >= clip.duration) continue;  // silence only
    std::vector<Span> phrase_spans;        // the stretches between phrase breaks
    {
      double at = first;
      for (const ProsodyEvent& e : phrases) {
        if (e.start > at) phrase_spans.push_back({at, e.start});
        at = std::max(at, e.end);
      }
      if (at < clip.duration) phrase_spans.push_back({at, clip.duration});
      // (what lies past the table moves nothing)
      std::erase_if(phrase_spans, [&](const Span& p) { return p.start >= length; });
      if (!phrase_spans.empty()) phrase_spans.back().end = std::min(phrase_spans.back().end, length);
    }
    if (phrase_spans.empty()) continue;
    std::vector<Span> utterances;  // phrases joined across silences shorter than kUtteranceGap
    for (const Span& s : phrase_spans)
      if (!utterances.empty() && s.start - utterances.back().end < b::kUtteranceGap)
        utterances.back().end = s.end;
      else
        utterances.push_back(s);

    const double seconds = length + kTail;
    const size_t n = size_t(std::ceil(seconds * b::kRate)) + 2;
    Clip out;
    out.start = offset;
    out.seconds = seconds;
    out.table.assign(n * kChannels, 0.0f);
    auto time_of = [](size_t i) { return double(i) / b::kRate; };
    auto channel = [&](size_t i, Channel c) -> float& { return out.table[i * kChannels + c]; };
    auto add_pulse = [&](Channel c, const Pulse& pulse, bool maximum) {
      const size_t from = size_t(std::max(0.0, std::floor(pulse.start * b::kRate)));
      const size_t to = std::min(n, size_t(std::ceil(pulse.end() * b::kRate)) + 1);
      for (size_t i = from; i < to; ++i) {
        const double v = pulse.at(time_of(i));
        float& slot = channel(i, c);
        slot = maximum ? std::max(slot, float(v)) : slot + float(v);
      }
    };
    Draws draw(settings.seed, 1);

    // Brows: the stronger accents, questions always, one raise per kBrowMinGap.
    {
      struct Raise {
        double start, end, size;
        bool question;
      };
      std::vector<Raise> wanted;
      for (const ProsodyEvent& e : accents) wanted.push_back({e.start, e.end, e.strength, false});
      for (const ProsodyEvent& e : questions) wanted.push_back({e.start, e.end, e.strength, true});
      std::stable_sort(wanted.begin(), wanted.end(), [](const Raise& x, const Raise& y) {
        return x.question != y.question ? x.question : x.size > y.size;
      });
      std::vector<Raise> chosen;
      for (const Raise& r : wanted)
        if (std::none_of(chosen.begin(), chosen.end(),
                         [&](const Raise& c) { return std::abs(c.start - r.start) < b::kBrowMinGap; }))
          chosen.push_back(r);
      for (const Raise& r : chosen) {
        const double peak =
            amount * (r.question ? b::kBrowQuestion + 0.2 * r.size : b::kBrowAccent + b::kBrowStrength * r.size);
        const double onset = std::max(0.0, r.start - 0.02);
        add_pulse(
            brow,
            {onset, b::kBrowAttack, std::max(r.end, onset + b::kBrowAttack + b::kBrowHold), b::kBrowRelease, peak},
            true);
        layer.decisions_.brow_raises.push_back(offset + onset);
      }
    }

    // The head: nods on stressed syllables and at phrase ends, a pose per phrase.
    {
      for (const ProsodyEvent& s : stresses) {
        const double onset = std::max(0.0, s.start - b::kNodLead);
        add_pulse(pitch,
                  {onset, b::kNodAttack, onset + b::kNodAttack, b::kNodRelease,
                   -amount * (b::kNod + b::kNodLoudness * s.strength)},
                  false);
        layer.decisions_.nods.push_back(offset + onset);
      }
      for (const Span& p : phrase_spans) {
        const double onset = std::max(p.start, p.end - 0.2);
        add_pulse(pitch, {onset, b::kNodAttack, onset + b::kNodAttack, b::kPhraseNodRelease, -amount * b::kPhraseNod},
                  false);
        layer.decisions_.nods.push_back(offset + onset);
      }
      // Poses: each phrase's, eased into from the one before.
      struct Pose {
        double at, yaw, roll, pitch;
      };
      std::vector<Pose> poses{{0.0, 0.0, 0.0, 0.0}};
      for (const Span& p : phrase_spans)
        poses.push_back({std::max(0.0, p.start - 0.1),
                         std::clamp(b::kPhraseYaw * draw.normal(), -b::kYawLimit, b::kYawLimit),
                         std::clamp(b::kPhraseRoll * draw.normal(), -b::kRollLimit, b::kRollLimit),
                         std::clamp(b::kPhrasePitch * draw.normal(), -b::kPitchLimit, b::kPitchLimit)});
      size_t k = 0;
      for (size_t i = 0; i < n; ++i) {
        const double t = time_of(i);
        while (k + 1 < poses.size() && poses[k + 1].at <= t) ++k;
        const Pose& now = poses[k];
        const Pose& before = k > 0 ? poses[k - 1] : now;
        const double w = ease((t - now.at) / b::kPoseChange);
        channel(i, yaw) += float(amount * (before.yaw + (now.yaw - before.yaw) * w));
        channel(i, roll) += float(amount * (before.roll + (now.roll - before.roll) * w));
        channel(i, pitch) += float(amount * (before.pitch + (now.pitch - before.pitch) * w));
      }
      // At rest outside the utterances: up from kWakeBefore ahead of each, down within
      // kRestAfter of its end.
      std::vector<float> gain(n, 0.0f);
      for (const Span& u : utterances) {
        const size_t from = size_t(std::max(0.0, std::floor((u.start - b::kWakeBefore) * b::kRate)));
        const size_t to = std::min(n, size_t(std::ceil((u.end + b::kRestAfter) * b::kRate)) + 1);
        for (size_t i = from; i < to; ++i) {
          const double t = time_of(i);
          const double g = t < u.start  ? ease((t - (u.start - b::kWakeBefore)) / b::kWakeBefore)
                           : t <= u.end ? 1.0
                                        : 1.0 - ease((t - u.end) / b::kRestAfter);
          gain[i] = std::max(gain[i], float(g));
        }
      }
      for (size_t i = 0; i < n; ++i)
        for (Channel c : {pitch, yaw, roll}) channel(i, c) *= gain[i];
    }

    // Gaze: away as most utterances begin, back before they end.
    for (const Span& u : utterances) {
      const double away = draw.uniform(), leave = draw.uniform() * b::kGazeLeaveBy, side = draw.uniform(),
                   width = b::kGazeAwayWidthMin + (b::kGazeAwayWidthMax - b::kGazeAwayWidthMin) * draw.uniform(),
                   height = b::kGazeAwayHeightMax * draw.uniform(),
                   hold = b::kGazeAwayMin + (b::kGazeAwayMax - b::kGazeAwayMin) * draw.uniform();
      if (away >= b::kGazeAwayShare || u.end - u.start < b::kMinUtteranceForGaze) continue;
      const double start = u.start + leave;
      const double back = std::min(start + hold, u.end - b::kGazeBackBefore);
      if (back - start < 0.3) continue;
      const double degrees = std::hypot(width, height);
      const double saccade = idle::kSaccadeBase + idle::kSaccadePerDegree * degrees;
      const double w = (side < 0.5 ? -1.0 : 1.0) * width / width_units * std::min(amount, 1.0);
      const double h = height / height_units * std::min(amount, 1.0);
      add_pulse(gaze_width, {start, saccade, back, saccade, w}, false);
      add_pulse(gaze_height, {start, saccade, back, saccade, h}, false);
      layer.decisions_.gaze_away.emplace_back(offset + start, offset + back + saccade);
    }

    // Blinks: at the phrase breaks first, then in the longest stretches, at a talking rate.
    {
      double speaking = 0.0;
      for (const Span& u : utterances) speaking += u.end - u.start;
      const size_t wanted = size_t(std::lround(speaking / 60.0 * b::kBlinksPerMinute));
      std::vector<double> blinks;
      auto fits = [&](double t) {
        return std::none_of(blinks.begin(), blinks.end(), [&](double o) { return std::abs(o - t) < b::kMinBlinkGap; });
      };
      // Longer breaks first: if there are more breaks than blinks, the short ones go without.
      std::vector<ProsodyEvent> breaks = phrases;
      std::stable_sort(breaks.begin(), breaks.end(),
                       [](const ProsodyEvent& x, const ProsodyEvent& y) { return x.end - x.start > y.end - y.start; });
      // As each utterance begins (with the gaze's turn away, as people do), then at the breaks,
      // the longest first, while the rate allows (a tenth over it, for a clip of many pauses).
      const size_t most = wanted + wanted / 10;
      for (const Span& u : utterances)
        if (const double t = std::max(0.0, u.start - b::kBlinkBeforeStart); blinks.size() < most && fits(t))
          blinks.push_back(t);
      for (const ProsodyEvent& e : breaks) {
        const double t = e.start + b::kBlinkAfterBreak;
        if (blinks.size() >= most) break;
        if (t < length && fits(t)) blinks.push_back(t);
      }
      std::vector<double> sorted = blinks;
      std::sort(sorted.begin(), sorted.end());
      while (blinks.size() < wanted) {
        // The longest stretch of speech without one (between an utterance's edges and the
        // blinks inside it): a blink in its middle, at a syllable's end if one is near.
        double best = 0.0, at = -1.0;
        for (const Span& u : utterances) {
          double before = u.start;
          for (auto it = std::upper_bound(sorted.begin(), sorted.end(), u.start); it != sorted.end() && *it < u.end;
               ++it) {
            if (*it - before > best) best = *it - before, at = 0.5 * (before + *it);
            before = *it;
          }
          if (u.end - before > best) best = u.end - before, at = 0.5 * (before + u.end);
        }
        if (at < 0.0 || best < 1.6 * b::kMinBlinkGap) break;
        for (const ProsodyEvent& s : stresses)
          if (std::abs(s.end - at) < 0.3) {
            at = s.end;
            break;
          }
        blinks.push_back(at);
        sorted.insert(std::upper_bound(sorted.begin(), sorted.end(), at), at);
      }
      std::sort(blinks.begin(), blinks.end());
      for (double t : blinks) {
        const double duration =
            std::clamp(draw.log_normal(idle::kBlinkMedian, idle::kBlinkSpread), idle::kMinBlink, idle::kMaxBlink);
        const double closing = duration * idle::kBlinkClosingShare;
        add_pulse(blink, {t, closing, t + closing, duration - closing, 1.0}, true);
        layer.decisions_.blinks.push_back(offset + t);
      }
    }
    layer.clips_.push_back(std::move(out));
  }
  std::sort(layer.clips_.begin(), layer.clips_.end(), [](const Clip& x, const Clip& y) { return x.start < y.start; });
  for (auto* list : {&layer.decisions_.blinks, &layer.decisions_.brow_raises, &layer.decisions_.nods})
    std::sort(list->begin(), list->end());
  return layer;
}

bool BehaviourLayer::drives(size_t parameter) const {
  if (clips_.empty()) return false;
  return std::find(std::begin(parameter_), std::end(parameter_), int(parameter)) != std::end(parameter_);
}

std::vector<std::pair<double, double>> BehaviourLayer::spans() const {
  std::vector<std::pair<double, double>> out;
  for (const Clip& c : clips_) out.emplace_back(c.start, c.start + c.seconds);
  return out;
}

void BehaviourLayer::apply(double frame, std::span<double> values) const {
  if (clips_.empty()) return;
  const double t = frame / fps_;
  const auto next =
      std::upper_bound(clips_.begin(), clips_.end(), t, [](double at, const Clip& c) { return at < c.start; });
  if (next == clips_.begin()) return;
  const Clip& clip = *(next - 1);
  const double local = (t - clip.start) * b::kRate;
  const size_t rows = clip.table.size() / kChannels;
  if (local < 0.0 || local >= double(rows - 1)) return;
  const size_t i = size_t(local);
  const double f = local - double(i);
  for (int c = 0; c < kChannels; ++c) {
    const int p = parameter_[c];
    if (p < 0 || size_t(p) >= values.size()) continue;
    const double v =
        clip.table[i * kChannels + size_t(c)] * (1.0 - f) + clip.table[(i + 1) * kChannels + size_t(c)] * f;
    double& value = values[size_t(p)];
    if (c == blink)
      value -= value * v;  // the lid closes by that share of how open it is
    else
      value += v;
    value = std::clamp(value, min_[size_t(p)], max_[size_t(p)]);
  }
}

}  // namespace mien
