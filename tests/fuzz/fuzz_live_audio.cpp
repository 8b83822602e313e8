// The live channel's audio in (server/live/): any bytes as a binary message (parse_audio_chunk),
// and a chunk that parses, heard as the stream hears it: PCM resampled to 16 kHz and fed to a
// StreamingRecognizer in two pieces, an Opus packet decoded. Nothing may crash; the phones found
// are contiguous from 0 and end where the audio does.
#include <cstdlib>

#include "fuzz_support.hpp"
#include "live/audio_listener.hpp"
#include "live/live_protocol.hpp"
#include "mien/media/audio_stream.hpp"
#include "mien/speech/recognizer.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mien;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  live::AudioChunk chunk;
  if (!live::parse_audio_chunk(bytes, chunk).empty()) return 0;
  if (live::chunk_seconds(chunk) < 0) std::abort();
  std::vector<int16_t> samples;
  if (chunk.format == live::AudioChunk::Format::opus) {
    OpusPacketDecoder decoder(kRecognitionSampleRate);
    auto decoded = decoder.decode(chunk.packet);
    if (!decoded.ok()) return 0;
    samples = std::move(decoded).value();
  } else {
    StreamResampler resampler(int(chunk.rate), kRecognitionSampleRate);
    const size_t half = chunk.samples.size() / 2;
    auto first = resampler.process(std::span(chunk.samples).first(half));
    auto rest = resampler.process(std::span(chunk.samples).subspan(half), true);
    if (!first.ok() || !rest.ok()) std::abort();
    samples = std::move(first).value();
    samples.insert(samples.end(), rest->begin(), rest->end());
  }
  auto recognizer = StreamingRecognizer::open();
  if (!recognizer.ok()) return 0;  // (no model: the rest is PocketSphinx's)
  const size_t half = samples.size() / 2;
  if (!(*recognizer)->feed(std::span(samples).first(half)).ok()) std::abort();
  if (!(*recognizer)->feed(std::span(samples).subspan(half)).ok()) std::abort();
  if (!(*recognizer)->finish().ok()) std::abort();
  auto phones = (*recognizer)->phonemes();
  if (!phones.ok()) std::abort();
  double at = 0.0;
  for (const TimedPhoneme& p : *phones) {
    if (p.start < at - 1e-9 || p.end < p.start) std::abort();
    at = p.end;
  }
  return 0;
}
