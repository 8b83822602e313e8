// RFC 9457 problem details (application/problem+json). Problems about the request's content
// carry an `errors` list of {pointer, message}, one per bad field.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "http/http_types.hpp"
#include "mien/json_reader.hpp"

namespace mien::http {

Response problem(int status, const std::string& title, const std::string& detail, const InputIssues& errors = {});

// A problem never tells a client where the server keeps its files: these folders (and anything
// in them) read as kHiddenPath in every problem's detail and messages. Called once, before the
// server answers (mien serve: its data, editor, asset and temporary folders, the executable's).
inline constexpr const char* kHiddenPath = "(the server's files)";
void hide_server_paths(const std::vector<std::filesystem::path>& paths);
// 422: the body is JSON but its content is wrong (ranges, names, shapes).
Response validation_problem(const InputIssues& errors);
// 400: the body is not I-JSON (malformed, a member name twice, nested too deep).
Response malformed_body_problem(const InputIssues& errors);
Response not_found(const std::string& detail);
// The standard reason phrase of a status ("Precondition Failed").
const char* status_title(int status);

}  // namespace mien::http
