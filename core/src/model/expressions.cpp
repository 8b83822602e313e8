#include "mien/model/expressions.hpp"

#include <fstream>

#include <nlohmann/json.hpp>

namespace mien {

// What distinguishes the two kinds of parameter-set file.
struct SetFileKind {
  const char* format;  // "mien-expressions"
  const char* list;    // "expressions"
  const char* first;   // the set every other is relative to: "neutral"
  bool mouth_only;     // visemes move the mouth and nothing else
};

namespace {
constexpr SetFileKind kExpressionFile{"mien-expressions", "expressions", "neutral", false};
constexpr SetFileKind kVisemeFile{"mien-visemes", "visemes", "sil", true};

}  // namespace

Result<ExpressionLibrary> ExpressionLibrary::load(const std::filesystem::path& file, const FaceModel& model) {
  return load_sets(file, model, kExpressionFile);
}

Result<ExpressionLibrary> ExpressionLibrary::load_visemes(const std::filesystem::path& file, const FaceModel& model) {
  return load_sets(file, model, kVisemeFile);
}

Result<ExpressionLibrary> ExpressionLibrary::load_sets(const std::filesystem::path& file, const FaceModel& model,
                                                       const SetFileKind& kind) {
  const std::string what = std::string(kind.list) + " " + file.string();
  std::ifstream in(file);
  if (!in) return Error{what + ": cannot open the file"};
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    return Error{what + ": " + e.what()};
  }
  if (doc.value("format", "") != kind.format || doc.value("version", 0) != 1 || !doc.contains(kind.list) ||
      !doc[kind.list].is_array())
    return Error{what + ": not a version 1 '" + kind.format + "' file"};
  ExpressionLibrary library;
  for (const auto& entry : doc.at(kind.list)) {
    if (!entry.is_object()) return Error{what + ": every entry must be an object"};
    Expression expression;
    expression.name = entry.value("name", "");
    expression.description = entry.value("description", "");
    NamedValues named;
    const nlohmann::json parameters = entry.value("parameters", nlohmann::json::object());
    for (const auto& [name, value] : parameters.items()) {
      if (!value.is_number()) return Error{what + ": '" + expression.name + "." + name + "' is not a number"};
      const int index = model.find_parameter(name);
      if (kind.mouth_only && index >= 0 && model.parameters[size_t(index)].group != "mouth")
        return Error{what + ": '" + expression.name + "." + name + "' is not a mouth parameter"};
      named.emplace_back(name, value.get<double>());
    }
    auto values = apply_named_values(model, default_parameters(model), named);
    if (!values.ok()) return Error{what + ": '" + expression.name + "': " + values.error().message};
    expression.values = std::move(values).value();
    if (library.find(expression.name)) return Error{what + ": '" + expression.name + "' is listed twice"};
    library.expressions_.push_back(std::move(expression));
  }
  if (library.expressions_.empty() || library.expressions_.front().name != kind.first)
    return Error{what + ": the first entry must be '" + kind.first + "'"};
  return library;
}

const Expression* ExpressionLibrary::find(std::string_view name) const {
  for (const Expression& expression : expressions_)
    if (expression.name == name) return &expression;
  return nullptr;
}

Result<ParameterValues> blend_parameters(const FaceModel& model, const ParameterValues& neutral,
                                         const std::vector<BlendTerm>& terms) {
  if (neutral.size() != model.parameters.size()) return Error{"blend: the neutral set has the wrong size"};
  ParameterValues result = neutral;
  for (const BlendTerm& term : terms) {
    if (!(term.weight >= 0.0 && term.weight <= 1.0))
      return Error{"blend: weight " + format_number(term.weight) + " is outside its range 0..1",
                   ErrorCode::invalid_input};
    if (term.values == nullptr || term.values->size() != neutral.size())
      return Error{"blend: an expression has the wrong size"};
    for (size_t i = 0; i < result.size(); ++i) result[i] += term.weight * ((*term.values)[i] - neutral[i]);
  }
  clamp_parameters(model, result);
  return result;
}

Result<ParameterValues> blend_expressions(const FaceModel& model, const ExpressionLibrary& library,
                                          const NamedValues& weights) {
  std::vector<BlendTerm> terms;
  for (const auto& [name, weight] : weights) {
    const Expression* expression = library.find(name);
    if (expression == nullptr) return Error{"unknown expression '" + name + "'", ErrorCode::invalid_input};
    if (!(weight >= 0.0 && weight <= 1.0))
      return Error{"expression '" + name + "': weight " + format_number(weight) + " is outside its range 0..1",
                   ErrorCode::invalid_input};
    terms.push_back({&expression->values, weight});
  }
  return blend_parameters(model, library.neutral().values, terms);
}

std::filesystem::path default_expressions_path() {
  return default_data_dir() / "expressions.json";
}

std::filesystem::path default_visemes_path() {
  return default_data_dir() / "visemes.json";
}

}  // namespace mien
