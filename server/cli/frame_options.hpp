// The options every picture-making command shares (render, export): what to show (expression,
// blend, set, animation) and how (mode, size, light, material, background, GL context).
#pragma once

#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "cli/cli_common.hpp"
#include "mien/animation/animation.hpp"
#include "mien/render/render.hpp"

namespace mien::cli {

struct FrameOptions {
  std::string expression, blend, viseme, set, mode = "smooth", light_pos, light_color, diffuse, specular, background;
  std::string context = "osmesa";
  std::string camera;   // "azimuth,elevation" in degrees
  std::string framing;  // face, head or bust; empty: face for a --viseme, else bust
  std::string model;    // an avatar (.glb) instead of the default head
  int width = kDefaultImageSize, height = kDefaultImageSize;
  double shininess = -1, ambient = -1;
  std::optional<double> zoom;  // unset: the framing's own distance
};

void add_frame_options(CLI::App& command, FrameOptions& options);

// The parameters before any animation: neutral, then --expression or --blend, then --viseme's
// mouth, then --set.
Result<ParameterValues> base_parameters(const FrameOptions& options, const LoadedModel& loaded);
// The scene from the options; `keeps_alpha` says whether the output format can be transparent.
Result<Scene> scene_from(const FrameOptions& options, const FaceModel& model, bool keeps_alpha,
                         std::string_view format_name);
Result<ContextKind> context_from(const FrameOptions& options);

}  // namespace mien::cli
