#include "mien/model/parameters.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>

namespace mien {

ParameterValues default_parameters(const FaceModel& model) {
  ParameterValues values;
  values.reserve(model.parameters.size());
  for (const Parameter& parameter : model.parameters) values.push_back(parameter.default_value);
  return values;
}

ParameterValues fit_parameters(const FaceModel& model, ParameterValues values) {
  for (size_t p = values.size(); p < model.parameters.size(); ++p) values.push_back(model.parameters[p].default_value);
  values.resize(model.parameters.size());
  return values;
}

Status validate_parameter(const Parameter& parameter, double value) {
  if (std::isfinite(value) && value >= parameter.min && value <= parameter.max) return Status::success();
  const std::string range = format_number(parameter.min) + ".." + format_number(parameter.max);
  if (!std::isfinite(value))
    return Error{"parameter '" + parameter.name + "': value " + format_number(value) +
                     " is not a finite number (range " + range + ")",
                 ErrorCode::invalid_input};
  return Error{"parameter '" + parameter.name + "': value " + format_number(value) + " is outside its range " + range,
               ErrorCode::invalid_input};
}

Status validate_parameters(const FaceModel& model, std::span<const double> values) {
  if (values.size() != model.parameters.size())
    return Error{"expected " + std::to_string(model.parameters.size()) + " parameter values, got " +
                 std::to_string(values.size())};
  for (size_t i = 0; i < values.size(); ++i)
    if (Status status = validate_parameter(model.parameters[i], values[i]); !status.ok()) return status;
  return Status::success();
}

Result<ParameterValues> apply_named_values(const FaceModel& model, ParameterValues base, const NamedValues& named) {
  if (base.size() != model.parameters.size()) base = default_parameters(model);
  for (const auto& [name, value] : named) {
    const int index = model.find_parameter(name);
    if (index < 0) return Error{"unknown parameter '" + name + "'", ErrorCode::invalid_input};
    if (Status status = validate_parameter(model.parameters[size_t(index)], value); !status.ok()) return status.error();
    base[size_t(index)] = value;
  }
  return base;
}

double clamp_parameter(const Parameter& parameter, double value) {
  if (std::isnan(value)) return parameter.default_value;
  return std::clamp(value, parameter.min, parameter.max);
}

void clamp_parameters(const FaceModel& model, std::span<double> values) {
  for (size_t i = 0; i < values.size() && i < model.parameters.size(); ++i)
    values[i] = clamp_parameter(model.parameters[i], values[i]);
}

NamedValues to_named_values(const FaceModel& model, std::span<const double> values) {
  NamedValues named;
  for (size_t i = 0; i < values.size() && i < model.parameters.size(); ++i)
    named.emplace_back(model.parameters[i].name, values[i]);
  return named;
}

}  // namespace mien
