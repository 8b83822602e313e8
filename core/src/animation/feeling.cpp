#include "mien/animation/feeling.hpp"

#include <algorithm>

#include "draws.hpp"
#include "mien/base/text.hpp"

namespace mien {

ExpressionFinder expression_finder(const FaceModel& model, const ExpressionLibrary& presets,
                                   const std::map<std::string, ParameterValues>* own) {
  return [&model, &presets, own](std::string_view name) -> std::optional<NamedValues> {
    const ParameterValues* values = nullptr;
    for (const std::string& key : {std::string(name), ascii_lowercase(name)}) {
      if (own)
        if (const auto found = own->find(key); found != own->end()) values = &found->second;
      if (!values)
        if (const Expression* preset = presets.find(key)) values = &preset->values;
      if (values) break;
    }
    if (!values) return std::nullopt;
    const ParameterValues& neutral = presets.neutral().values;
    NamedValues out;
    for (size_t p = 0; p < model.parameters.size() && p < values->size(); ++p)
      if (p >= neutral.size() || (*values)[p] != neutral[p]) out.emplace_back(model.parameters[p].name, (*values)[p]);
    return out;
  };
}

FeelingLayer FeelingLayer::build(const FaceModel& model, std::span<const SpeechClip> clips, double fps) {
  FeelingLayer layer;
  layer.ramp_ = kExpressionRampSeconds * fps;
  layer.drives_.assign(model.parameters.size(), false);
  for (const Parameter& p : model.parameters) {
    layer.min_.push_back(p.min);
    layer.max_.push_back(p.max);
  }
  for (const SpeechClip& clip : clips)
    for (const ClipExpression& e : clip.expressions) {
      Span span{clip.start_frame + e.start * fps, clip.start_frame + e.end * fps, e.intensity, {}};
      for (const auto& [name, value] : e.parameters)
        if (const int p = model.find_parameter(name); p >= 0) {
          span.targets.emplace_back(size_t(p), value);
          layer.drives_[size_t(p)] = true;
        }
      if (!span.targets.empty() && span.end > span.start && span.intensity > 0) layer.spans_.push_back(std::move(span));
    }
  std::stable_sort(layer.spans_.begin(), layer.spans_.end(),
                   [](const Span& a, const Span& b) { return a.start < b.start; });
  double latest = -1e300;
  for (const Span& s : layer.spans_) layer.latest_end_.push_back(latest = std::max(latest, s.end));
  return layer;
}

void FeelingLayer::apply(double frame, std::span<double> values) const {
  // The first span that may still reach `frame`: ends (with its fall) at or after it.
  const auto first = std::lower_bound(latest_end_.begin(), latest_end_.end(), frame - ramp_);
  for (size_t i = size_t(first - latest_end_.begin()); i < spans_.size(); ++i) {
    const Span& s = spans_[i];
    if (frame < s.start - ramp_) break;  // in start order: none later reaches it
    if (frame > s.end + ramp_) continue;
    double weight = 1.0;
    if (ramp_ > 0 && frame < s.start) weight = motion::ease(1.0 - (s.start - frame) / ramp_);
    if (ramp_ > 0 && frame > s.end) weight = motion::ease(1.0 - (frame - s.end) / ramp_);
    weight *= s.intensity;
    for (const auto& [p, target] : s.targets) {
      if (p >= values.size()) continue;
      double& v = values[p];
      v = std::clamp(v + weight * (target - v), min_[p], max_[p]);
    }
  }
}

}  // namespace mien
