#include "mien/animation/idle.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "animation/draws.hpp"

namespace mien {

using motion::degrees_per_unit;
using motion::Draws;
using motion::ease;
using motion::kTau;

IdleLayer IdleLayer::build(const FaceModel& model, const IdleSettings& settings, double fps, double end_seconds,
                           const std::vector<bool>& keyed, const std::vector<std::pair<double, double>>& speaking,
                           const std::vector<std::pair<double, double>>& led) {
  IdleLayer layer;
  if (!settings.enabled) return layer;
  layer.active_ = true;
  layer.fps_ = fps;
  layer.amount_ = std::clamp(settings.amount, 0.0, kMaxIdleAmount);
  layer.horizon_ = std::max(idle::kMinHorizon, end_seconds + idle::kHorizonPastEnd);
  auto free_parameter = [&](const char* name) {
    const int p = model.find_parameter(name);
    return p >= 0 && !(size_t(p) < keyed.size() && keyed[size_t(p)]) ? p : -1;
  };
  layer.eyelid_ = free_parameter("eyelid");
  layer.gaze_width_ = free_parameter("gazewidth");
  layer.gaze_height_ = free_parameter("gazeheight");
  const char* head[3] = {"xangle", "yangle", "zangle"};
  for (int a = 0; a < 3; ++a) layer.head_[a] = free_parameter(head[a]);
  for (const Parameter& p : model.parameters) {
    layer.min_.push_back(p.min);
    layer.max_.push_back(p.max);
  }

  // Blinks: a renewal process, faster while speaking.
  {
    Draws draw(settings.seed, 1);
    auto speaks_at = [&](double t) {
      return std::any_of(speaking.begin(), speaking.end(), [t](const auto& s) { return t >= s.first && t < s.second; });
    };
    double t = draw.uniform() * 60.0 / idle::kBlinksPerMinute;  // the first one, some way in
    while (t < layer.horizon_) {
      const double duration =
          std::clamp(draw.log_normal(idle::kBlinkMedian, idle::kBlinkSpread), idle::kMinBlink, idle::kMaxBlink);
      layer.blinks_.push_back({t, duration});
      const double rate = speaks_at(t) ? idle::kBlinksPerMinuteSpeaking : idle::kBlinksPerMinute;
      // A log-normal interval whose mean is 60 / rate: its median is the mean / e^(σ²/2).
      const double mean = 60.0 / rate;
      const double median = mean / std::exp(0.5 * idle::kBlinkIntervalSpread * idle::kBlinkIntervalSpread);
      t += std::max(idle::kMinBlinkInterval, draw.log_normal(median, idle::kBlinkIntervalSpread));
    }
  }
  // Fixations and the saccades between them.
  {
    Draws draw(settings.seed, 2);
    const double width_units = degrees_per_unit(model, layer.gaze_width_, idle::kGazeWidthDegrees);
    const double height_units = degrees_per_unit(model, layer.gaze_height_, idle::kGazeHeightDegrees);
    double t = 0.0, width = 0.0, height = 0.0;  // degrees from the resting gaze
    layer.fixations_.push_back({0.0, 0.0, 0.0, 0.0});
    while (t < layer.horizon_) {
      t += std::clamp(draw.log_normal(idle::kFixationMedian, idle::kFixationSpread), idle::kMinFixation,
                      idle::kMaxFixation);
      double next_width = 0.0, next_height = 0.0;
      if (draw.uniform() * idle::kReturnHome >= 1.0) {
        next_width = std::clamp(idle::kGazeSpreadWidth * draw.normal(), -idle::kGazeLimitWidth, idle::kGazeLimitWidth);
        next_height =
            std::clamp(idle::kGazeSpreadHeight * draw.normal(), -idle::kGazeLimitHeight, idle::kGazeLimitHeight);
      }
      const double amplitude = std::hypot(next_width - width, next_height - height) * layer.amount_;
      width = next_width;
      height = next_height;
      layer.fixations_.push_back({t, idle::kSaccadeBase + idle::kSaccadePerDegree * amplitude,
                                  layer.amount_ * width / width_units, layer.amount_ * height / height_units});
    }
  }
  // Where a speaker's behaviour leads, no blink of idle life's, and its gaze rests at home.
  if (!led.empty()) {
    auto in_led = [&](double t) {
      return std::any_of(led.begin(), led.end(), [t](const auto& s) { return t >= s.first && t < s.second; });
    };
    std::erase_if(layer.blinks_, [&](const IdleBlink& b) { return in_led(b.start) || in_led(b.start + b.duration); });
    for (Fixation& f : layer.fixations_)
      if (in_led(f.start)) f.width = f.height = 0.0;
    for (const auto& [start, end] : led)
      if (start > 0.0 && start < layer.horizon_) layer.fixations_.push_back({start, 0.06, 0.0, 0.0});
    std::stable_sort(layer.fixations_.begin(), layer.fixations_.end(),
                     [](const Fixation& a, const Fixation& b) { return a.start < b.start; });
  }
  // The head's drift: per axis three sines whose amplitudes add up to the axis's bound.
  {
    Draws draw(settings.seed, 3);
    const double bounds[3] = {idle::kHeadDriftPitch, idle::kHeadDriftYaw, idle::kHeadDriftRoll};
    const double shares[3] = {0.5, 0.3, 0.2};
    for (int a = 0; a < 3; ++a)
      for (double share : shares) {
        const double period =
            idle::kHeadDriftShortest + (idle::kHeadDriftLongest - idle::kHeadDriftShortest) * draw.uniform();
        layer.head_sines_[a].push_back({layer.amount_ * bounds[a] * share, 1.0 / period, kTau * draw.uniform()});
      }
    layer.breath_phase_ = kTau * draw.uniform();
  }
  return layer;
}

bool IdleLayer::drives(size_t parameter) const {
  if (!active_) return false;
  const int p = int(parameter);
  return p == eyelid_ || p == gaze_width_ || p == gaze_height_ || p == head_[0] || p == head_[1] || p == head_[2];
}

void IdleLayer::apply(double frame, std::span<double> values) const {
  if (!active_) return;
  double t = std::max(0.0, frame / fps_);
  if (t >= horizon_) t = std::fmod(t, horizon_);
  auto add = [&](int p, double delta) {
    if (p < 0 || size_t(p) >= values.size()) return;
    values[size_t(p)] = std::clamp(values[size_t(p)] + delta, min_[size_t(p)], max_[size_t(p)]);
  };
  // The blink under way, if any: the last one that started.
  if (eyelid_ >= 0 && size_t(eyelid_) < values.size()) {
    const auto next =
        std::upper_bound(blinks_.begin(), blinks_.end(), t, [](double at, const IdleBlink& b) { return at < b.start; });
    if (next != blinks_.begin()) {
      const IdleBlink& b = *(next - 1);
      const double phase = (t - b.start) / b.duration;
      if (phase < 1.0) {
        const double closed = phase < idle::kBlinkClosingShare
                                  ? ease(phase / idle::kBlinkClosingShare)
                                  : 1.0 - ease((phase - idle::kBlinkClosingShare) / (1.0 - idle::kBlinkClosingShare));
        const double open = values[size_t(eyelid_)];
        add(eyelid_, -open * closed);
      }
    }
  }
  // The gaze: the fixation it is at, or the saccade into it.
  if (fixations_.size() > 1) {
    const auto next = std::upper_bound(fixations_.begin(), fixations_.end(), t,
                                       [](double at, const Fixation& f) { return at < f.start; });
    const Fixation& now = *(next - 1);
    const Fixation& before = next - 1 == fixations_.begin() ? now : *(next - 2);
    const double moved = now.saccade > 0.0 ? ease((t - now.start) / now.saccade) : 1.0;
    add(gaze_width_, before.width + (now.width - before.width) * moved);
    add(gaze_height_, before.height + (now.height - before.height) * moved);
  }
  // The head: drift, and breathing on the nod (the head rises as the chest fills).
  for (int a = 0; a < 3; ++a) {
    double degrees = 0.0;
    for (const Sine& s : head_sines_[a]) degrees += s.amplitude * std::sin(kTau * s.frequency * t + s.phase);
    if (a == 0) {
      const double breaths = idle::kBreathsPerMinute / 60.0;
      degrees += amount_ * idle::kBreathPitch * 0.5 * (1.0 - std::cos(kTau * breaths * t + breath_phase_));
    }
    add(head_[a], degrees);
  }
}

}  // namespace mien
