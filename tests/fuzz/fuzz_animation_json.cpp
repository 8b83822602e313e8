// The animation file reader (mien/animation/animation.hpp) on arbitrary bytes: it must refuse what is
// not a valid animation with issues, never crash, and what it accepts must write back and read
// again as the same animation.
#include <cstdlib>

#include "fuzz_support.hpp"
#include "mien/animation/animation.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const mien::FaceModel& model = mien::fuzz::model();
  mien::InputIssues issues;
  auto animation = mien::parse_animation(mien::fuzz::text(data, size), model, &issues);
  if (animation.ok() != issues.empty()) std::abort();
  if (animation.ok()) {
    auto again = mien::animation_from_json(mien::animation_to_json(*animation), model);
    if (!again.ok() || !(*again == *animation)) std::abort();
    auto clip = mien::AnimationClip::compile(*animation, model, mien::default_parameters(model), mien::Light{});
    if (clip.ok()) (void)clip->sample(animation->last_frame() / 2);
  }
  return 0;
}
