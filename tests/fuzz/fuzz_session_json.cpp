// A stored session's state (what the session database holds) read back from arbitrary bytes:
// refused with a message, or read into a session that writes back to the same state.
#include <cstdlib>

#include "fuzz_support.hpp"
#include "sessions/session.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const mien::FaceModel& model = mien::fuzz::model();
  mien::InputIssues issues;
  const auto state = mien::parse_json(mien::fuzz::text(data, size), issues);
  if (!state) return 0;
  auto session = mien::sessions::state_from_json(*state, model);
  if (!session.ok()) {
    if (session.error().message.empty()) std::abort();
    return 0;
  }
  auto again = mien::sessions::state_from_json(mien::sessions::state_to_json(*session, model), model);
  if (!again.ok() || again->parameters != session->parameters || !(again->animation == session->animation))
    std::abort();
  return 0;
}
