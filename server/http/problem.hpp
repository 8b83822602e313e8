// RFC 9457 problem details (application/problem+json): the one way an Error becomes an HTTP
// answer. Its code picks the status and title (the table in problem.cpp is the only place that
// maps codes to statuses), its issues become the `errors` list of {pointer, message}, and the
// headers a status needs come with it: ETag of the current revision with 412, Retry-After with
// 503, WWW-Authenticate with 401.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "http/http_types.hpp"
#include "mien/base/error.hpp"

namespace mien::http {

Response problem(const Error& error);
// A revision's strong ETag ("r12"): what a session's answers and a 412 carry.
std::string etag_of(int64_t revision);
// The status an ErrorCode answers with.
int status_of(ErrorCode code);
// For statuses the HTTP library chose itself (its own 400, 404 of a static file, 413): the
// same body, for a status no Error made.
Response transport_problem(int status, const std::string& detail);

// A problem never tells a client where the server keeps its files: these folders (and anything
// in them) read as kHiddenPath in every problem's detail and messages. Called once, before the
// server answers (mien serve: its data, editor, asset and temporary folders, the executable's).
inline constexpr const char* kHiddenPath = "(the server's files)";
void hide_server_paths(const std::vector<std::filesystem::path>& paths);
// The standard reason phrase of a status ("Precondition Failed").
const char* status_title(int status);

}  // namespace mien::http
