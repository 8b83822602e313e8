// The export loop that every picture of an animation goes through, whoever asks for it (the
// `mien export` command, the server's export jobs): compile the animation, step through the
// frame range, sample each frame, render it, hand the picture on. What the pictures become (a
// GIF, a WebM, PNG files or a tar of them) is the caller's.
#pragma once

#include <functional>

#include "mien/animation/animation.hpp"
#include "mien/media/image.hpp"

namespace mien {

// Draws one frame: the sampled parameters, in the scene with the sampled light.
using FrameRenderer = std::function<Result<Image>(const ParameterValues& parameters, const Scene& scene)>;
// Takes the picture of the range's frame `index` (0, 1, …).
using FrameSink = std::function<Status(size_t index, const Image& picture)>;

// `base` and `scene.light` are what tracks without keys hold. Stops at the first error, and
// with one when `stop` (checked before each frame) says so.
Status render_animation_frames(const Animation& animation, const FaceModel& model, const ParameterValues& base,
                               const Scene& scene, const FrameRange& range, const FrameRenderer& render,
                               const FrameSink& take, const std::function<bool()>& stop = nullptr);

}  // namespace mien
