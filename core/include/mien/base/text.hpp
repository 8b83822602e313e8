// Text helpers every layer may use.
#pragma once

#include <string>
#include <string_view>

namespace mien {

// `text` with its ASCII letters in lower case (names, extensions, voices: never prose).
std::string ascii_lowercase(std::string_view text);

}  // namespace mien
