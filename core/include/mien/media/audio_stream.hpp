// Audio that arrives in pieces (the live channel's audio in, docs/live.md): resampled and decoded
// piece by piece, each keeping its state from one piece to the next, so that the pieces sound
// as the whole would.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "mien/base/error.hpp"

struct SRC_STATE_tag;
struct OpusDecoder;

namespace mien {

// A stream from one sample rate to another, through libsamplerate (its fastest sinc filter:
// what lip sync needs of speech, at a fraction of the medium quality's cost).
class StreamResampler {
 public:
  StreamResampler(int from, int to);
  StreamResampler(const StreamResampler&) = delete;
  StreamResampler& operator=(const StreamResampler&) = delete;
  ~StreamResampler();

  int from() const { return from_; }
  // The next piece at the new rate; `last` flushes what the filter holds.
  Result<std::vector<int16_t>> process(std::span<const int16_t> samples, bool last = false);

 private:
  int from_, to_;
  SRC_STATE_tag* state_ = nullptr;
};

// Opus packets of one mono stream, decoded at `rate` (any of Opus's: 8, 12, 16, 24, 48 kHz).
class OpusPacketDecoder {
 public:
  explicit OpusPacketDecoder(int rate);
  OpusPacketDecoder(const OpusPacketDecoder&) = delete;
  OpusPacketDecoder& operator=(const OpusPacketDecoder&) = delete;
  ~OpusPacketDecoder();

  // The packet's samples; a packet that is not Opus is invalid_input with libopus's reason.
  Result<std::vector<int16_t>> decode(std::string_view packet);

 private:
  int rate_;
  OpusDecoder* decoder_ = nullptr;
};

}  // namespace mien
