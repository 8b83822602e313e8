#include "mien/animation/frame_export.hpp"

namespace mien {

Status render_animation_frames(const Animation& animation, const FaceModel& model, const ParameterValues& base,
                               const Scene& scene, const FrameRange& range, const FrameRenderer& render,
                               const FrameSink& take, const std::function<bool()>& stop) {
  auto clip = AnimationClip::compile(animation, model, base, scene.light);
  if (!clip.ok()) return clip.error();
  // One frame's worth of memory, whatever the length: each picture is handed on as it is drawn.
  SampledFrame sampled;
  sampled.parameters.resize(model.parameters.size());
  Scene shown = scene;
  const size_t count = range.count();
  for (size_t i = 0; i < count; ++i) {
    if (stop && stop()) return Error{"the export was stopped", ErrorCode::busy};
    clip->sample_into(range.frame(i), sampled);
    shown.light = sampled.light;
    auto picture = render(sampled.parameters, shown);
    if (!picture.ok()) return picture.error();
    if (Status s = take(i, *picture); !s.ok()) return s;
  }
  return Status::success();
}

}  // namespace mien
