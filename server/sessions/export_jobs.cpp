#include "sessions/export_jobs.hpp"

#include <archive.h>
#include <archive_entry.h>

#include "base/shared_library.hpp"
#include "mien/animation/frame_export.hpp"
#include "mien/io/gltf_export.hpp"
#include "mien/media/gif_writer.hpp"
#include "mien/media/image.hpp"
#include "sessions/session_service.hpp"

namespace mien::sessions {
namespace {

// libarchive is opened the first time a tar is written: linked, it and its compressors, libxml2
// and ICU were loaded by every start of `mien`.
#define MIEN_ARCHIVE_FUNCTIONS(X)   \
  X(archive_write_new)              \
  X(archive_write_set_format_ustar) \
  X(archive_write_open)             \
  X(archive_write_free)             \
  X(archive_write_header)           \
  X(archive_write_data)             \
  X(archive_write_close)            \
  X(archive_entry_new)              \
  X(archive_entry_free)             \
  X(archive_entry_set_pathname)     \
  X(archive_entry_set_size)         \
  X(archive_entry_set_filetype)     \
  X(archive_entry_set_perm)
MIEN_LIBRARY_TABLE(ArchiveApi, MIEN_ARCHIVE_FUNCTIONS);

const Result<const ArchiveApi*>& libarchive_library() {
  return base::load_library<ArchiveApi>("libarchive.so.13", "PNG frame exports (a tar)");
}
// Only after libarchive_library() has loaded it (TarWriter::open).
const ArchiveApi& libarchive() {
  return **libarchive_library();
}

// A tar (POSIX ustar) of files in memory, through libarchive.
class TarWriter {
 public:
  TarWriter() : archive_(libarchive().archive_write_new()) {
    libarchive().archive_write_set_format_ustar(archive_);
    libarchive().archive_write_open(archive_, this, nullptr, &TarWriter::write_callback, nullptr);
  }
  ~TarWriter() { libarchive().archive_write_free(archive_); }

  bool add(const std::string& name, const std::vector<uint8_t>& bytes) {
    archive_entry* entry = libarchive().archive_entry_new();
    libarchive().archive_entry_set_pathname(entry, name.c_str());
    libarchive().archive_entry_set_size(entry, la_int64_t(bytes.size()));
    libarchive().archive_entry_set_filetype(entry, AE_IFREG);
    libarchive().archive_entry_set_perm(entry, 0644);
    const bool ok = libarchive().archive_write_header(archive_, entry) == ARCHIVE_OK &&
                    libarchive().archive_write_data(archive_, bytes.data(), bytes.size()) == la_ssize_t(bytes.size());
    libarchive().archive_entry_free(entry);
    return ok;
  }
  std::string finish() {
    libarchive().archive_write_close(archive_);
    return std::move(out_);
  }

 private:
  static la_ssize_t write_callback(archive*, void* self, const void* buffer, size_t length) {
    static_cast<TarWriter*>(self)->out_.append(static_cast<const char*>(buffer), length);
    return la_ssize_t(length);
  }
  archive* archive_;
  std::string out_;
};

}  // namespace

namespace {
// The output frames step through the animation's at the ratio of the two frame rates.
double export_fps(const ExportSpec& spec) {
  return spec.fps > 0 ? spec.fps : spec.animation.fps;
}
FrameRange export_range(const ExportSpec& spec) {
  return {spec.from, spec.to, spec.animation.fps / export_fps(spec)};
}
}  // namespace

long export_frame_count(const ExportSpec& spec) {
  if (spec.format == JobFormat::glb) return 1;
  return long(export_range(spec).count());
}

namespace {

const char* format_name(JobFormat f) {
  switch (f) {
    case JobFormat::gif:
      return "gif";
    case JobFormat::png_frames:
      return "png-frames";
    case JobFormat::webm:
      return "webm";
    case JobFormat::glb:
      return "glb";
  }
  return "gif";
}

}  // namespace

std::string export_spec_to_json(const ExportSpec& spec, const FaceModel& reference) {
  Session frozen;  // the session's state when the export was asked for
  frozen.model = spec.model;
  frozen.parameters = spec.base;
  frozen.scene = spec.scene;
  frozen.animation = spec.animation;
  const nlohmann::json out = {
      {"format", format_name(spec.format)},
      {"width", spec.width},
      {"height", spec.height},
      {"from", spec.from},
      {"to", spec.to},
      {"fps", spec.fps},
      {"file_rest_pose", spec.file_rest_pose},
      {"video", {{"crf", spec.video.crf}, {"bitrate_kbps", spec.video.bitrate_kbps}, {"speed", spec.video.speed}}},
      {"state", state_to_json(frozen, reference)}};
  return out.dump();
}

Result<ExportSpec> export_spec_from_json(const std::string& text, const FaceModel& reference) {
  const auto j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_object() || !j.contains("state")) return Error{"the job's spec is not an export's"};
  ExportSpec spec;
  try {
    const std::string format = j.at("format").get<std::string>();
    for (JobFormat f : {JobFormat::gif, JobFormat::png_frames, JobFormat::webm, JobFormat::glb})
      if (format == format_name(f)) spec.format = f;
    spec.width = j.at("width").get<int>();
    spec.height = j.at("height").get<int>();
    spec.from = j.at("from").get<double>();
    spec.to = j.at("to").get<double>();
    spec.fps = j.at("fps").get<double>();
    spec.file_rest_pose = j.value("file_rest_pose", false);  // jobs stored before it: the pose shown
    spec.video.crf = j.at("video").at("crf").get<int>();
    spec.video.bitrate_kbps = j.at("video").at("bitrate_kbps").get<int>();
    spec.video.speed = j.at("video").at("speed").get<int>();
  } catch (const nlohmann::json::exception& e) {
    return Error{std::string("the job's spec: ") + e.what()};
  }
  auto frozen = state_from_json(j["state"], reference);
  if (!frozen.ok()) return Error{"the job's spec: " + frozen.error().message};
  spec.model = frozen->model;
  spec.base = frozen->parameters;
  spec.scene = frozen->scene;
  spec.animation = frozen->animation;
  return spec;
}

Result<JobOutput> run_export(const std::shared_ptr<const FaceModel>& shared_model, const RenderFrame& render,
                             const ExportSpec& spec, JobControl& control) {
  const FaceModel& model = *shared_model;
  if (spec.format == JobFormat::glb) {
    auto file = export_glb(model, spec.animation, spec.base, GlbOptions{spec.from, spec.to, spec.file_rest_pose});
    if (!file.ok()) return file.error();
    control.progress(1);
    return JobOutput{.bytes = std::string(file->bytes.begin(), file->bytes.end()),
                     .content_type = "model/gltf-binary",
                     .filename = "animation.glb"};
  }
  const double fps = export_fps(spec);
  GifWriter gif(spec.width, spec.height, fps);
  std::optional<WebmWriter> webm;
  if (spec.format == JobFormat::webm) {
    VideoOptions video = spec.video;
    video.width = spec.width;
    video.height = spec.height;
    video.fps = fps;
    webm.emplace(video, spec.sound);
  }
  std::optional<TarWriter> tar;  // PNG frames only
  if (spec.format == JobFormat::png_frames) {
    if (const auto& library = libarchive_library(); !library.ok()) return library.error();
    tar.emplace();
  }
  Status made = render_animation_frames(
      spec.animation, model, spec.base, spec.scene, export_range(spec),
      [&](const ParameterValues& parameters, const Scene& scene) {
        return render(shared_model, parameters, scene, spec.width, spec.height);
      },
      [&](size_t i, const Image& image) -> Status {
        if (webm) {
          if (Status s = webm->add(image); !s.ok()) return s;
        } else if (spec.format == JobFormat::gif) {
          if (Status s = gif.add(image); !s.ok()) return s;
        } else {
          auto png = encode_image(image, ImageFormat::png);
          if (!png.ok()) return png.error();
          char name[32];
          std::snprintf(name, sizeof name, "frame-%05zu.png", i);
          if (!tar->add(name, *png)) return Error{"could not write the tar"};
        }
        control.progress(long(i) + 1);
        return Status::success();
      },
      [&] { return control.stopping(); });
  if (!made.ok()) return made.error();
  JobOutput out;
  if (spec.format == JobFormat::png_frames) {
    out.bytes = tar->finish();
  } else {
    auto finished = webm ? webm->finish() : gif.finish();
    if (!finished.ok()) return finished.error();
    out.bytes.assign(finished->begin(), finished->end());
  }
  switch (spec.format) {
    case JobFormat::gif:
      out.content_type = "image/gif";
      out.filename = "animation.gif";
      break;
    case JobFormat::webm:
      out.content_type = "video/webm";
      out.filename = "animation.webm";
      break;
    case JobFormat::png_frames:
      out.content_type = "application/x-tar";
      out.filename = "frames.tar";
      break;
    case JobFormat::glb:
      break;  // returned above
  }
  return out;
}

}  // namespace mien::sessions
