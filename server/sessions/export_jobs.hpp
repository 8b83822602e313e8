// Export jobs: an animation rendered to a WebM video with sound, a GIF or a tar of PNG frames on
// the job queue's render lane, its frames streaming into the file; or written as glTF.
#pragma once

#include <functional>
#include <memory>
#include <optional>

#include "mien/animation/animation.hpp"
#include "mien/media/audio.hpp"
#include "mien/media/webm_writer.hpp"
#include "mien/model/face_model.hpp"
#include "mien/render/render.hpp"
#include "sessions/job_queue.hpp"

namespace mien::sessions {

inline constexpr long kMaxJobFrames = 3000;  // 2 minutes at 25 fps

enum class JobFormat { gif, png_frames, webm, glb };  // glb: nothing rendered (mien/io/gltf_export.hpp)

struct ExportSpec {
  JobFormat format = JobFormat::gif;
  int width = 256, height = 256;
  double from = 0, to = 0;          // the animation's frames, inclusive
  double fps = 0;                   // output frames per second; 0: the animation's (one per frame)
  VideoOptions video;               // webm: quality and speed (its size and fps are set from the above)
  std::optional<SoundTrack> sound;  // webm: the sound from `from` on; none, no audio track
  Animation animation;
  ParameterValues base;
  Scene scene;
  std::string model;  // the session's ("" for the built-in head)
  // glb: the rest pose the avatar's file had (raised arms as it left them), not the one shown.
  bool file_rest_pose = false;
};

// Renders one frame; the server passes its render pool's, so export frames take turns with
// interactive ones on the same renderers.
using RenderFrame = std::function<Result<Image>(std::shared_ptr<const FaceModel>, const ParameterValues&, const Scene&,
                                                int width, int height)>;

// How many frames a spec renders (a glb: one step, since nothing is rendered).
long export_frame_count(const ExportSpec& spec);

// The spec as a job stores it (JSON), and back; the sound is not stored: the runner makes it
// again from the animation. `reference` is the built-in head, whose parameters every model has.
std::string export_spec_to_json(const ExportSpec& spec, const FaceModel& reference);
Result<ExportSpec> export_spec_from_json(const std::string& text, const FaceModel& reference);

// Runs the export (JobLane::render): one progress step per frame.
Result<JobOutput> run_export(const std::shared_ptr<const FaceModel>& model, const RenderFrame& render,
                             const ExportSpec& spec, JobControl& control);

}  // namespace mien::sessions
