// The feeling a clip's text chose (mien/speech/text_marks.hpp; docs/speech.md, "Feeling in the
// text"): each clip's expressions blended over the face while it speaks. It comes after the
// animation's keys and before speech, so the mouth keeps its visemes and the smile, the frown,
// the brows and the lids stay around them; behaviour and idle life add to it as to the keys.
#pragma once

#include <map>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "mien/model/expressions.hpp"
#include "mien/model/face_model.hpp"
#include "mien/speech/speech.hpp"

namespace mien {

// What a mark's name means (for expression_clip_marks): the session's own expression of that
// name (`own`, values in `model`'s order; may be null), else the preset; matched exactly, else
// ignoring case. The values are kept where they differ from the presets' neutral face. The
// finder refers to its arguments: use it while they live.
ExpressionFinder expression_finder(const FaceModel& model, const ExpressionLibrary& presets,
                                   const std::map<std::string, ParameterValues>* own = nullptr);

class FeelingLayer {
 public:
  FeelingLayer() = default;
  static FeelingLayer build(const FaceModel& model, std::span<const SpeechClip> clips, double fps);

  bool empty() const { return spans_.empty(); }
  bool drives(size_t parameter) const { return parameter < drives_.size() && drives_[parameter]; }
  // Blends the expressions at `frame` into `values` (one per parameter). An expression rises
  // over kExpressionRampSeconds before its start and falls over as long after its end; where
  // two meet, the later one wins. Allocates nothing.
  void apply(double frame, std::span<double> values) const;

 private:
  struct Span {
    double start = 0.0, end = 0.0;  // frames
    double intensity = 1.0;
    std::vector<std::pair<size_t, double>> targets;  // parameter, value
  };
  std::vector<Span> spans_;         // in start order
  std::vector<double> latest_end_;  // the latest end of spans_[0..i], for the search
  std::vector<bool> drives_;
  std::vector<double> min_, max_;
  double ramp_ = 0.0;  // frames
};

}  // namespace mien
