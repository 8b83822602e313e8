// The one way an Error becomes an HTTP answer (server/http/problem.cpp).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "http/problem.hpp"

namespace mien::http {
namespace {

TEST(Problem, EveryErrorCodeHasOneStatus) {
  const std::vector<std::pair<ErrorCode, int>> expected = {{ErrorCode::failed, 500},
                                                           {ErrorCode::invalid_input, 422},
                                                           {ErrorCode::malformed_input, 400},
                                                           {ErrorCode::not_found, 404},
                                                           {ErrorCode::stale_revision, 412},
                                                           {ErrorCode::lost_race, 412},
                                                           {ErrorCode::nothing_to_do, 409},
                                                           {ErrorCode::conflict, 409},
                                                           {ErrorCode::busy, 503},
                                                           {ErrorCode::unavailable, 503},
                                                           {ErrorCode::unauthenticated, 401},
                                                           {ErrorCode::forbidden, 403},
                                                           {ErrorCode::unsupported_media, 415},
                                                           {ErrorCode::too_large, 413},
                                                           {ErrorCode::headers_too_large, 431},
                                                           {ErrorCode::method_not_allowed, 405},
                                                           {ErrorCode::insufficient_storage, 507}};
  for (const auto& [code, status] : expected) {
    EXPECT_EQ(status_of(code), status) << int(code);
    const Response r = problem(Error{"why", code});
    EXPECT_EQ(r.status, status);
    EXPECT_EQ(r.content_type, "application/problem+json");
    const auto body = nlohmann::json::parse(r.body);
    EXPECT_EQ(body["status"], status);
    EXPECT_EQ(body["title"], status_title(status));
    EXPECT_EQ(body["detail"], "why");
  }
}

TEST(Problem, CarriesThePointersAndTheHeadersItsStatusNeeds) {
  const Response invalid = problem(Error{"", ErrorCode::invalid_input, {{"/a", "bad"}, {"/b/0", "worse"}}});
  const auto body = nlohmann::json::parse(invalid.body);
  ASSERT_EQ(body["errors"].size(), 2u);
  EXPECT_EQ(body["errors"][1]["pointer"], "/b/0");
  EXPECT_EQ(body["detail"], "/a: bad (and 1 more)");  // from the issues when the message is empty

  const Response stale = problem(Error{.message = "old", .code = ErrorCode::stale_revision, .current_revision = 7});
  EXPECT_EQ(stale.headers.at("ETag"), "\"r7\"");
  EXPECT_EQ(problem(Error{"old", ErrorCode::stale_revision}).headers.count("ETag"), 0u);  // when none is known

  const Response busy = problem(Error{.message = "full", .code = ErrorCode::busy, .retry_after_seconds = 5});
  EXPECT_EQ(busy.headers.at("Retry-After"), "5");
  EXPECT_EQ(problem(Error{"down", ErrorCode::unavailable}).headers.at("Retry-After"), "1");  // at least a second
  EXPECT_EQ(problem(Error{"who?", ErrorCode::unauthenticated}).headers.at("WWW-Authenticate"), "Bearer");
}

}  // namespace
}  // namespace mien::http
