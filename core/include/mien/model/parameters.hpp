// Parameter values are plain arrays in the model's parameter order. These helpers check and
// convert them; every message names the parameter, the value and the allowed range.
#pragma once

#include <span>
#include <string>
#include <utility>
#include <vector>

#include "mien/base/error.hpp"
#include "mien/base/numbers.hpp"
#include "mien/model/face_model.hpp"

namespace mien {

using ParameterValues = std::vector<double>;
using NamedValues = std::vector<std::pair<std::string, double>>;

ParameterValues default_parameters(const FaceModel& model);
// `values` (of the built-in head's parameters, as sessions hold them) for `model`: an avatar's
// parameters after the built-in head's (its own viseme shapes, moved by speech) at their defaults.
ParameterValues fit_parameters(const FaceModel& model, ParameterValues values);

// "parameter 'jawangle': value 40 is outside its range 0..25" and friends.
Status validate_parameter(const Parameter& parameter, double value);
Status validate_parameters(const FaceModel& model, std::span<const double> values);

// Applies name=value pairs on top of `base`; unknown names and invalid values are errors.
Result<ParameterValues> apply_named_values(const FaceModel& model, ParameterValues base, const NamedValues& named);

// For editors: pulls a value into its range (NaN becomes the default).
double clamp_parameter(const Parameter& parameter, double value);
void clamp_parameters(const FaceModel& model, std::span<double> values);

NamedValues to_named_values(const FaceModel& model, std::span<const double> values);

}  // namespace mien
