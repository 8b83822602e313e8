// Numbers as messages and documents show them.
#pragma once

#include <string>

namespace mien {

// The shortest form that reads back as the same double ("0.1", "25", "1e-07"); "NaN",
// "Infinity" and "-Infinity" for the values JSON has no number for.
std::string format_number(double value);

}  // namespace mien
