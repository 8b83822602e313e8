// Idle life (mien/animation/idle.hpp, docs/animation.md "Idle life"): a minute of it, sampled finely, blinks
// at the documented rate with documented durations, keeps every parameter inside its documented
// bounds, is the same for a seed, and leaves what the user keyed and the mouth alone.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "mien/animation/animation.hpp"
#include "mien/animation/idle.hpp"
#include "mien/model/parameters.hpp"
#include "unit/test_support.hpp"

namespace mien {
namespace {

using test::model;  // (test_support.hpp)
size_t index_of(const char* name) {
  return size_t(model().find_parameter(name));
}

Animation idle_animation(uint32_t seed, double amount = 1.0) {
  Animation a;
  a.fps = 25;
  a.idle = {true, seed, amount};
  return a;
}

AnimationClip compiled(const Animation& a, const ParameterValues& base = default_parameters(model())) {
  auto clip = AnimationClip::compile(a, model(), base, Light{});
  EXPECT_TRUE(clip.ok()) << clip.error().message;
  return std::move(clip).value();
}

// Samples `seconds` of a clip `rate` times a second: one row of parameters per sample.
std::vector<ParameterValues> sampled(const AnimationClip& clip, double seconds, double rate = 1000.0) {
  std::vector<ParameterValues> rows;
  SampledFrame frame;
  frame.parameters.resize(model().parameters.size());
  for (int i = 0; i < int(seconds * rate); ++i) {
    clip.sample_into(double(i) / rate * clip.fps(), frame);
    rows.push_back(frame.parameters);
  }
  return rows;
}

struct MeasuredBlink {
  double start, duration;
};
// Blinks as the eyelid shows them: each stretch where it is below its open value.
std::vector<MeasuredBlink> blinks_in(const std::vector<ParameterValues>& rows, double rate, double open) {
  std::vector<MeasuredBlink> out;
  const size_t eyelid = index_of("eyelid");
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows[i][eyelid] >= open - 1e-9) continue;
    size_t j = i;
    while (j < rows.size() && rows[j][eyelid] < open - 1e-9) ++j;
    out.push_back({double(i) / rate, double(j - i) / rate});
    i = j;
  }
  return out;
}

TEST(Idle, AMinuteBlinksAtThePublishedRateEachBlinkAsLongAsPublished) {
  constexpr double kRate = 1000.0;
  const auto rows = sampled(compiled(idle_animation(7)), 60.0, kRate);
  const auto blinks = blinks_in(rows, kRate, 1.0);
  // 17 a minute on average (Bentivoglio et al. 1997); one minute of a log-normal renewal process
  // with a spread of 0.5 lands within about two standard deviations of it.
  EXPECT_GE(blinks.size(), 11u);
  EXPECT_LE(blinks.size(), 23u);
  double closest = INFINITY;
  for (size_t b = 0; b < blinks.size(); ++b) {
    // 100 to 400 ms from the lid's first fall to open (a sample's worth of slack each side).
    EXPECT_GE(blinks[b].duration, idle::kMinBlink - 2.0 / kRate) << b;
    EXPECT_LE(blinks[b].duration, idle::kMaxBlink + 2.0 / kRate) << b;
    if (b > 0) closest = std::min(closest, blinks[b].start - blinks[b - 1].start);
  }
  EXPECT_GE(closest, idle::kMinBlinkInterval - 1e-3);
  // Each blink closes the lids fully: the lowest sample of each is nearly shut.
  const size_t eyelid = index_of("eyelid");
  for (const MeasuredBlink& b : blinks) {
    double lowest = 1.0;
    for (size_t i = size_t(b.start * kRate); i < size_t((b.start + b.duration) * kRate); ++i)
      lowest = std::min(lowest, rows[i][eyelid]);
    EXPECT_LT(lowest, 0.02) << b.start;
  }
}

TEST(Idle, TheRateHoldsOverManySeedsAndQuickensWhileSpeaking) {
  // Ten seeds of ten minutes each: the mean rate is the published one within 5 %.
  double blinks = 0.0;
  for (uint32_t seed = 1; seed <= 10; ++seed) {
    const IdleLayer layer = IdleLayer::build(model(), {true, seed, 1.0}, 25, 600, {}, {});
    for (const IdleBlink& b : layer.blinks()) blinks += b.start < 600.0 ? 1.0 : 0.0;
  }
  EXPECT_NEAR(blinks / 100.0, idle::kBlinksPerMinute, 0.05 * idle::kBlinksPerMinute);
  // Speaking all along: the conversational rate.
  double speaking = 0.0;
  for (uint32_t seed = 1; seed <= 10; ++seed) {
    const IdleLayer layer = IdleLayer::build(model(), {true, seed, 1.0}, 25, 600, {}, {{0.0, 700.0}});
    for (const IdleBlink& b : layer.blinks()) speaking += b.start < 600.0 ? 1.0 : 0.0;
  }
  EXPECT_NEAR(speaking / 100.0, idle::kBlinksPerMinuteSpeaking, 0.05 * idle::kBlinksPerMinuteSpeaking);
}

TEST(Idle, EveryParameterStaysInsideItsDocumentedBounds) {
  for (double amount : {1.0, 2.0}) {
    const auto rows = sampled(compiled(idle_animation(11, amount)), 60.0, 100.0);
    const ParameterValues rest = default_parameters(model());
    struct Bound {
      const char* name;
      double low, high;  // about the rest value
    };
    const Bound bounds[] = {
        {"eyelid", -1.0, 0.0},
        {"gazewidth", -amount * idle::kGazeLimitWidth / 28.0, amount * idle::kGazeLimitWidth / 28.0},
        {"gazeheight", -amount * idle::kGazeLimitHeight / 20.0, amount * idle::kGazeLimitHeight / 20.0},
        {"xangle", -amount * idle::kHeadDriftPitch, amount * (idle::kHeadDriftPitch + idle::kBreathPitch)},
        {"yangle", -amount * idle::kHeadDriftYaw, amount * idle::kHeadDriftYaw},
        {"zangle", -amount * idle::kHeadDriftRoll, amount * idle::kHeadDriftRoll},
    };
    std::vector<double> low(rest.size(), INFINITY), high(rest.size(), -INFINITY);
    for (const ParameterValues& row : rows)
      for (size_t p = 0; p < row.size(); ++p) {
        low[p] = std::min(low[p], row[p] - rest[p]);
        high[p] = std::max(high[p], row[p] - rest[p]);
      }
    for (size_t p = 0; p < rest.size(); ++p) {
      const std::string& name = model().parameters[p].name;
      const Bound* bound = nullptr;
      for (const Bound& b : bounds)
        if (name == b.name) bound = &b;
      if (!bound) {
        EXPECT_EQ(low[p], 0.0) << name << " is not idle's to move";
        EXPECT_EQ(high[p], 0.0) << name;
        continue;
      }
      EXPECT_GE(low[p], bound->low - 1e-9) << name << " × " << amount;
      EXPECT_LE(high[p], bound->high + 1e-9) << name << " × " << amount;
      // And it does move: at least a fifth of its room (the eyelid all of it).
      EXPECT_GT(high[p] - low[p], 0.2 * (bound->high - bound->low)) << name << " × " << amount;
    }
  }
}

TEST(Idle, TheEyesJumpBetweenFixationsAtTheMainSequencesSpeed) {
  constexpr double kRate = 1000.0;
  const auto rows = sampled(compiled(idle_animation(3)), 60.0, kRate);
  const size_t width = index_of("gazewidth"), height = index_of("gazeheight");
  // A saccade: a run of samples in which the gaze moves; between them it holds still.
  int saccades = 0;
  double longest_still = 0.0, still = 0.0;
  for (size_t i = 1; i < rows.size(); ++i) {
    const bool moving = rows[i][width] != rows[i - 1][width] || rows[i][height] != rows[i - 1][height];
    if (!moving) {
      still += 1.0 / kRate;
      continue;
    }
    size_t j = i;
    while (j < rows.size() && (rows[j][width] != rows[j - 1][width] || rows[j][height] != rows[j - 1][height])) ++j;
    const double degrees = std::hypot((rows[j - 1][width] - rows[i - 1][width]) * 28.0,
                                      (rows[j - 1][height] - rows[i - 1][height]) * 20.0);
    const double seconds = double(j - i) / kRate;
    EXPECT_NEAR(seconds, idle::kSaccadeBase + idle::kSaccadePerDegree * degrees, 2.0 / kRate) << degrees << "°";
    ++saccades;
    longest_still = std::max(longest_still, still);
    still = 0.0;
    i = j - 1;
  }
  // Fixations of about a second: tens of saccades a minute, none held past the longest fixation.
  EXPECT_GT(saccades, 20);
  EXPECT_LT(saccades, 100);
  EXPECT_LE(longest_still, idle::kMaxFixation + 0.01);
}

TEST(Idle, TheSameSeedGivesTheSameMotionAndAnotherSeedAnother) {
  const auto a = sampled(compiled(idle_animation(42)), 20.0, 50.0);
  const auto b = sampled(compiled(idle_animation(42)), 20.0, 50.0);
  const auto c = sampled(compiled(idle_animation(43)), 20.0, 50.0);
  EXPECT_TRUE(a == b);
  EXPECT_FALSE(a == c);
  // Without idle life nothing moves.
  Animation off = idle_animation(42);
  off.idle.enabled = false;
  const auto still = sampled(compiled(off), 5.0, 50.0);
  for (const ParameterValues& row : still) EXPECT_TRUE(row == default_parameters(model()));
}

TEST(Idle, KeyedParametersAndSpeechsMouthWin) {
  Animation a = idle_animation(5);
  a.keyframes = {{0, "", {{"eyelid", 0.8}, {"yangle", 10.0}}, std::nullopt},
                 {50, "", {{"eyelid", 0.6}, {"yangle", -10.0}}, std::nullopt}};
  Animation keys_only = a;
  keys_only.idle.enabled = false;
  const auto with_idle = sampled(compiled(a), 30.0, 50.0), without = sampled(compiled(keys_only), 30.0, 50.0);
  bool eyes_moved = false, head_moved = false;
  for (size_t i = 0; i < with_idle.size(); ++i) {
    EXPECT_EQ(with_idle[i][index_of("eyelid")], without[i][index_of("eyelid")]) << "the keyed eyelid wins";
    EXPECT_EQ(with_idle[i][index_of("yangle")], without[i][index_of("yangle")]) << "the keyed turn wins";
    eyes_moved = eyes_moved || with_idle[i][index_of("gazewidth")] != without[i][index_of("gazewidth")];
    head_moved = head_moved || with_idle[i][index_of("xangle")] != without[i][index_of("xangle")];
  }
  EXPECT_TRUE(eyes_moved && head_moved) << "what is not keyed still lives";
  // The mouth is never idle's: every mouth parameter is what the curves say.
  for (size_t p = 0; p < model().parameters.size(); ++p)
    if (model().parameters[p].group == "mouth") {
      for (size_t i = 0; i < with_idle.size(); ++i)
        ASSERT_EQ(with_idle[i][p], without[i][p]) << model().parameters[p].name;
    }
}

TEST(Idle, SettingsRoundTripThroughTheAnimationFile) {
  Animation a = idle_animation(7, 0.5);
  const auto back = animation_from_json(animation_to_json(a), model());
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->idle, a.idle);
  EXPECT_EQ(animation_to_json(a)["idle"], (nlohmann::json{{"enabled", true}, {"seed", 7}, {"amount", 0.5}}));
  // A file without it: no idle life.
  auto older = parse_animation(R"({"format":"mien-animation","version":3})", model());
  ASSERT_TRUE(older.ok());
  EXPECT_FALSE(older->idle.enabled);
}

}  // namespace
}  // namespace mien
