// Expressions are parameter sets. Blending happens in parameter space:
//   p = p_neutral + Σ w_k (p_k − p_neutral),  0 ≤ w_k ≤ 1   (docs/architecture.md)
// so a blend is itself a parameter set (and can be stored as a key frame).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/model/face_model.hpp"
#include "mien/model/parameters.hpp"

namespace mien {

struct Expression {
  std::string name;
  std::string description;
  ParameterValues values;  // every parameter, model order
};

struct SetFileKind;

// A named list of parameter sets: the expressions, or the visemes (mouth shapes for speech).
class ExpressionLibrary {
 public:
  // Reads core/data/expressions.json; values a preset leaves out are the model defaults.
  static Result<ExpressionLibrary> load(const std::filesystem::path& file, const FaceModel& model);
  // Reads core/data/visemes.json: the same form, "sil" first, mouth parameters only.
  static Result<ExpressionLibrary> load_visemes(const std::filesystem::path& file, const FaceModel& model);

  const Expression* find(std::string_view name) const;
  const std::vector<Expression>& expressions() const { return expressions_; }
  // The first set ("neutral", or "sil" for visemes).
  const Expression& neutral() const { return expressions_.front(); }

 private:
  static Result<ExpressionLibrary> load_sets(const std::filesystem::path& file, const FaceModel& model,
                                             const SetFileKind& kind);
  std::vector<Expression> expressions_;  // "neutral" first
};

struct BlendTerm {
  const ParameterValues* values = nullptr;
  double weight = 0.0;
};

// The blend formula above; the result is clamped into each parameter's range.
Result<ParameterValues> blend_parameters(const FaceModel& model, const ParameterValues& neutral,
                                         const std::vector<BlendTerm>& terms);

// Blends presets by name, e.g. {{"fear", 0.5}, {"sad", 0.5}}.
Result<ParameterValues> blend_expressions(const FaceModel& model, const ExpressionLibrary& library,
                                          const NamedValues& weights);

std::filesystem::path default_expressions_path();
std::filesystem::path default_visemes_path();

}  // namespace mien
