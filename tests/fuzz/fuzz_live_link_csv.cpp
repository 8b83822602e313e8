// Live Link Face takes (PUT …/animation as text/csv, `mien import`): arbitrary bytes are refused
// with at least one issue, or give rows at rising times whose fitted key frames make a valid
// animation file.
#include <cstdlib>

#include "fuzz_support.hpp"
#include "mien/io/arkit.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const mien::FaceModel& model = mien::fuzz::model();
  static const auto mapping = mien::ArkitMapping::shared(model);
  if (!mapping) std::abort();
  mien::InputIssues issues;
  auto take = mien::parse_live_link_csv(mien::fuzz::text(data, size), issues);
  if (!take.ok()) {
    if (issues.empty()) std::abort();
    return 0;
  }
  if (!(take->fps >= mien::kMinFps && take->fps <= mien::kMaxFps)) std::abort();
  for (size_t i = 1; i < take->seconds.size(); ++i)
    if (!(take->seconds[i] > take->seconds[i - 1])) std::abort();
  mien::TakeFit fit;
  auto animation = mien::animation_from_take(model, *mapping, *take, mien::default_parameters(model), fit);
  if (!animation.ok()) return 0;
  if (!(fit.rms >= 0 && fit.rms <= 1 && fit.worst >= 0 && fit.worst <= 1)) std::abort();
  // What the fit made reads back as an animation file.
  if (!mien::animation_from_json(mien::animation_to_json(*animation), model).ok()) std::abort();
  return 0;
}
