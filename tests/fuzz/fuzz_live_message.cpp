// The live channel's text messages (server/live/): any bytes read as a message, and given to the
// clause splitter in pieces of a size the first byte chooses, as a model's tokens come. Nothing
// may crash, and no clause is empty or longer than kMaxClauseBytes.
#include <cstdlib>

#include "fuzz_support.hpp"
#include "live/clause_splitter.hpp"
#include "live/live_protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes = mien::fuzz::text(data, size);
  mien::live::Command command;
  (void)mien::live::parse_command(bytes, command);
  if (size == 0) return 0;
  const size_t piece = 1 + data[0] % 16;
  mien::live::ClauseSplitter splitter;
  auto check = [](const std::string& clause) {
    if (clause.empty() || clause.size() > mien::live::kMaxClauseBytes) std::abort();
  };
  for (size_t at = 1; at < size; at += piece) {
    splitter.add(bytes.substr(at, piece));
    while (auto clause = splitter.next()) check(*clause);
  }
  const std::string rest = splitter.flush();
  if (splitter.pending_bytes() != 0) std::abort();
  (void)rest;
  return 0;
}
