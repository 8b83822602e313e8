// RFC 9457 problem details (application/problem+json). Validation problems carry an `errors`
// list of {pointer, message}, one per bad field.
#pragma once

#include <string>
#include <vector>

#include "http/http_types.hpp"

namespace mien::http {

struct FieldError {
  std::string pointer;  // RFC 6901 JSON pointer into the request ("" for the whole body)
  std::string message;
};

Response problem(int status, const std::string& title, const std::string& detail,
                 const std::vector<FieldError>& errors = {});
Response validation_problem(const std::vector<FieldError>& errors);  // 422
Response not_found(const std::string& detail);

}  // namespace mien::http
