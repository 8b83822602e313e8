#include "mien/media/audio_stream.hpp"

#include <cmath>
#include <string>

#include <opus/opus.h>
#include <samplerate.h>

namespace mien {

StreamResampler::StreamResampler(int from, int to) : from_(from), to_(to) {
  if (from_ != to_) {
    int error = 0;
    state_ = src_new(SRC_SINC_FASTEST, 1, &error);
  }
}

StreamResampler::~StreamResampler() {
  if (state_) src_delete(state_);
}

Result<std::vector<int16_t>> StreamResampler::process(std::span<const int16_t> samples, bool last) {
  if (from_ == to_) return std::vector<int16_t>(samples.begin(), samples.end());
  if (!state_) return Error{"resampling: libsamplerate could not start"};
  std::vector<float> in(samples.size());
  if (!in.empty()) src_short_to_float_array(samples.data(), in.data(), int(in.size()));
  const double ratio = double(to_) / double(from_);
  std::vector<float> out(size_t(std::ceil(double(in.size()) * ratio)) + 64);
  std::vector<int16_t> result;
  SRC_DATA data{};
  data.data_in = in.data();
  data.input_frames = long(in.size());
  data.src_ratio = ratio;
  data.end_of_input = last ? 1 : 0;
  // Until all is taken in (and, at the end, all the filter holds is out).
  for (;;) {
    data.data_out = out.data();
    data.output_frames = long(out.size());
    if (const int e = src_process(state_, &data); e != 0) return Error{std::string("resampling: ") + src_strerror(e)};
    const size_t made = size_t(data.output_frames_gen);
    result.resize(result.size() + made);
    if (made) src_float_to_short_array(out.data(), result.data() + result.size() - made, int(made));
    data.data_in += data.input_frames_used;
    data.input_frames -= data.input_frames_used;
    if (data.input_frames <= 0 && (!last || made == 0)) break;
  }
  return result;
}

OpusPacketDecoder::OpusPacketDecoder(int rate) : rate_(rate) {
  int error = 0;
  decoder_ = opus_decoder_create(rate_, 1, &error);
  if (error != OPUS_OK) decoder_ = nullptr;
}

OpusPacketDecoder::~OpusPacketDecoder() {
  if (decoder_) opus_decoder_destroy(decoder_);
}

Result<std::vector<int16_t>> OpusPacketDecoder::decode(std::string_view packet) {
  if (!decoder_) return Error{"Opus: the decoder could not start"};
  const auto* bytes = reinterpret_cast<const unsigned char*>(packet.data());
  const int samples = opus_decoder_get_nb_samples(decoder_, bytes, opus_int32(packet.size()));
  if (samples < 0) return Error{std::string("not an Opus packet: ") + opus_strerror(samples), ErrorCode::invalid_input};
  if (samples == 0) return std::vector<int16_t>{};  // (a packet of no frames: nothing to decode into)
  std::vector<int16_t> out(static_cast<size_t>(samples));
  const int made = opus_decode(decoder_, bytes, opus_int32(packet.size()), out.data(), samples, 0);
  if (made < 0) return Error{std::string("not an Opus packet: ") + opus_strerror(made), ErrorCode::invalid_input};
  out.resize(size_t(made));
  return out;
}

}  // namespace mien
