#include "mien/expressions.hpp"

#include <fstream>

#include <nlohmann/json.hpp>

namespace mien {

Result<ExpressionLibrary> ExpressionLibrary::load(const std::filesystem::path& file, const FaceModel& model) {
  std::ifstream in(file);
  if (!in) return Error{"expressions " + file.string() + ": cannot open the file"};
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    return Error{"expressions " + file.string() + ": " + e.what()};
  }
  if (doc.value("format", "") != "mien-expressions" || doc.value("version", 0) != 1)
    return Error{"expressions " + file.string() + ": not a version 1 'mien-expressions' file"};
  ExpressionLibrary library;
  for (const auto& entry : doc.at("expressions")) {
    Expression expression;
    expression.name = entry.value("name", "");
    expression.description = entry.value("description", "");
    NamedValues named;
    const nlohmann::json parameters = entry.value("parameters", nlohmann::json::object());
    for (const auto& [name, value] : parameters.items()) {
      if (!value.is_number())
        return Error{"expressions " + file.string() + ": '" + expression.name + "." + name + "' is not a number"};
      named.emplace_back(name, value.get<double>());
    }
    auto values = apply_named_values(model, default_parameters(model), named);
    if (!values.ok())
      return Error{"expressions " + file.string() + ": '" + expression.name + "': " + values.error().message};
    expression.values = std::move(values).value();
    if (library.find(expression.name))
      return Error{"expressions " + file.string() + ": '" + expression.name + "' is listed twice"};
    library.expressions_.push_back(std::move(expression));
  }
  if (library.expressions_.empty() || library.expressions_.front().name != "neutral")
    return Error{"expressions " + file.string() + ": the first expression must be 'neutral'"};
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
      return Error{"blend: weight " + format_number(term.weight) + " is outside its range 0..1"};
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
    if (expression == nullptr) return Error{"unknown expression '" + name + "'"};
    if (!(weight >= 0.0 && weight <= 1.0))
      return Error{"expression '" + name + "': weight " + format_number(weight) + " is outside its range 0..1"};
    terms.push_back({&expression->values, weight});
  }
  return blend_parameters(model, library.neutral().values, terms);
}

std::filesystem::path default_expressions_path() {
  return default_data_dir() / "expressions.json";
}

}  // namespace mien
