#include "mien/media/webm_writer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <deque>
#include <numeric>
#include <string>

#include <ebml/EbmlHead.h>
#include <ebml/EbmlSubHead.h>
#include <ebml/EbmlVoid.h>
#include <ebml/MemIOCallback.h>
#include <libyuv/convert.h>
#include <matroska/KaxBlock.h>
#include <matroska/KaxCluster.h>
#include <matroska/KaxCues.h>
#include <matroska/KaxInfo.h>
#include <matroska/KaxSeekHead.h>
#include <matroska/KaxSegment.h>
#include <matroska/KaxSemantic.h>
#include <matroska/KaxTracks.h>
#include <opus/opus.h>
#include <samplerate.h>
#include <vpx/vp8cx.h>
#include <vpx/vpx_encoder.h>

namespace mien {
namespace {

using namespace libebml;
using namespace libmatroska;

constexpr int64_t kTimecodeScale = 1'000'000;  // block times in milliseconds, as WebM asks
constexpr int kOpusFrame = 960;                // 20 ms at 48 kHz
constexpr int64_t kOpusFrameNs = 20'000'000;
constexpr uint64_t kOpusSeekPreRollNs = 80'000'000;  // RFC 7845: 80 ms before a seek point
constexpr int kVideoTrack = 1, kAudioTrack = 2;
constexpr double kKeyFrameSeconds = 2.0;  // a seek point every two seconds
constexpr size_t kResampleChunk = 4096;   // source samples per libsamplerate call

// The OpusHead packet (RFC 7845 §5.1) that Matroska's A_OPUS carries as its CodecPrivate.
std::vector<uint8_t> opus_head(int channels, int pre_skip, int input_rate) {
  std::vector<uint8_t> head = {'O', 'p', 'u', 's', 'H', 'e', 'a', 'd', 1, uint8_t(channels)};
  head.push_back(uint8_t(pre_skip & 0xff));
  head.push_back(uint8_t(pre_skip >> 8));
  for (int shift = 0; shift < 32; shift += 8) head.push_back(uint8_t((input_rate >> shift) & 0xff));
  head.insert(head.end(), {0, 0, 0});  // output gain 0 dB, channel mapping family 0
  return head;
}

std::string vpx_error(vpx_codec_ctx_t& codec, const char* what) {
  const char* detail = vpx_codec_error_detail(&codec);
  return std::string("encode: vp9: ") + what + ": " + vpx_codec_error(&codec) +
         (detail ? std::string(" (") + detail + ")" : "");
}

}  // namespace

std::vector<std::pair<std::string, std::string>> video_option_issues(const VideoOptions& o) {
  std::vector<std::pair<std::string, std::string>> issues;
  auto range = [](int lo, int hi) {
    return "must be a whole number from " + std::to_string(lo) + " to " + std::to_string(hi);
  };
  if (o.width < 1 || o.width > 16384) issues.emplace_back("width", range(1, 16384));
  if (o.height < 1 || o.height > 16384) issues.emplace_back("height", range(1, 16384));
  if (!(o.fps >= 1 && o.fps <= 120)) issues.emplace_back("fps", "must be from 1 to 120");
  if (o.crf < kMinCrf || o.crf > kMaxCrf) issues.emplace_back("crf", range(kMinCrf, kMaxCrf));
  if (o.bitrate_kbps != 0 && (o.bitrate_kbps < kMinVideoBitrate || o.bitrate_kbps > kMaxVideoBitrate))
    issues.emplace_back("bitrate", range(kMinVideoBitrate, kMaxVideoBitrate) + " (kbit/s)");
  if (o.speed < kMinVideoSpeed || o.speed > kMaxVideoSpeed)
    issues.emplace_back("speed", range(kMinVideoSpeed, kMaxVideoSpeed));
  return issues;
}

// The container: libmatroska elements written to a seekable buffer in memory, clusters as the
// blocks come, and the seek head, duration, cues and segment size put right at the end.
class WebmMuxer {
 public:
  WebmMuxer(const VideoOptions& video, const std::vector<uint8_t>* opus_private, uint64_t codec_delay_ns)
      : out_(1 << 16) {
    EbmlHead head;
    GetChild<EDocType>(head).SetValue("webm");
    GetChild<EDocTypeVersion>(head).SetValue(4);
    GetChild<EDocTypeReadVersion>(head).SetValue(2);
    head.Render(out_, true);

    segment_.WriteHead(out_, 8);
    seek_space_.SetSize(120);  // the seek head goes here at the end
    seek_space_.Render(out_);

    KaxInfo& info = GetChild<KaxInfo>(segment_);
    GetChild<KaxTimecodeScale>(info).SetValue(kTimecodeScale);
    duration_ = &GetChild<KaxDuration>(info);
    duration_->SetPrecision(EbmlFloat::FLOAT_64);
    duration_->SetValue(0.0);
    GetChild<KaxMuxingApp>(info).SetValue(L"libmatroska");
    GetChild<KaxWritingApp>(info).SetValue(L"Mien");
    info.Render(out_);
    seek_head_.IndexThis(info, segment_);

    KaxTracks& tracks = GetChild<KaxTracks>(segment_);
    KaxTrackEntry& v = GetChild<KaxTrackEntry>(tracks);
    v.SetGlobalTimecodeScale(kTimecodeScale);
    GetChild<KaxTrackNumber>(v).SetValue(kVideoTrack);
    GetChild<KaxTrackUID>(v).SetValue(kVideoTrack);
    GetChild<KaxTrackType>(v).SetValue(1);  // video
    GetChild<KaxTrackFlagLacing>(v).SetValue(0);
    GetChild<KaxCodecID>(v).SetValue("V_VP9");
    GetChild<KaxTrackDefaultDuration>(v).SetValue(uint64_t(std::llround(1e9 / video.fps)));
    KaxTrackVideo& picture = GetChild<KaxTrackVideo>(v);
    GetChild<KaxVideoPixelWidth>(picture).SetValue(uint64_t(video.width));
    GetChild<KaxVideoPixelHeight>(picture).SetValue(uint64_t(video.height));
    video_track_ = &v;
    if (opus_private) {
      KaxTrackEntry& a = GetNextChild<KaxTrackEntry>(tracks, v);
      a.SetGlobalTimecodeScale(kTimecodeScale);
      GetChild<KaxTrackNumber>(a).SetValue(kAudioTrack);
      GetChild<KaxTrackUID>(a).SetValue(kAudioTrack);
      GetChild<KaxTrackType>(a).SetValue(2);  // audio
      GetChild<KaxTrackFlagLacing>(a).SetValue(0);
      GetChild<KaxTrackLanguage>(a).SetValue("und");
      GetChild<KaxCodecID>(a).SetValue("A_OPUS");
      GetChild<KaxCodecPrivate>(a).CopyBuffer(opus_private->data(), uint32(opus_private->size()));
      GetChild<KaxCodecDelay>(a).SetValue(codec_delay_ns);
      GetChild<KaxSeekPreRoll>(a).SetValue(kOpusSeekPreRollNs);
      KaxTrackAudio& sound = GetChild<KaxTrackAudio>(a);
      GetChild<KaxAudioSamplingFreq>(sound).SetValue(double(kOpusSampleRate));
      GetChild<KaxAudioChannels>(sound).SetValue(1);
      audio_track_ = &a;
    }
    tracks.Render(out_);
    seek_head_.IndexThis(tracks, segment_);
    cues_.SetGlobalTimecodeScale(kTimecodeScale);
  }

  // An unfinished file still renders its open cluster: that is what hands the cue references
  // of its key frames back (libmatroska asserts on cues that still hold some).
  ~WebmMuxer() { close_cluster(); }

  // Video blocks: a key frame starts a cluster, so every cluster can be decoded from its start.
  void add_video(const uint8_t* data, size_t size, int64_t time_ns, bool key) {
    if (key || !cluster_) open_cluster(time_ns);
    KaxBlockBlob* blob = add_blob(BLOCK_BLOB_ALWAYS_SIMPLE);
    blob->AddFrameAuto(*video_track_, uint64_t(time_ns),
                       *new DataBuffer(const_cast<uint8_t*>(data), uint32(size), nullptr, true), LACING_NONE,
                       key ? nullptr : last_video_);
    if (key) cues_.AddBlockBlob(*blob);
    last_video_ = blob;
  }

  // Opus blocks; the last one says how many of its samples are padding to drop.
  void add_audio(const uint8_t* data, size_t size, int64_t time_ns, int64_t discard_padding_ns) {
    if (!cluster_) open_cluster(time_ns);
    KaxBlockBlob* blob = add_blob(discard_padding_ns > 0 ? BLOCK_BLOB_NO_SIMPLE : BLOCK_BLOB_ALWAYS_SIMPLE);
    blob->AddFrameAuto(*audio_track_, uint64_t(time_ns),
                       *new DataBuffer(const_cast<uint8_t*>(data), uint32(size), nullptr, true), LACING_NONE);
    if (discard_padding_ns > 0) {
      KaxBlockGroup& group = *blob;
      GetChild<KaxDiscardPadding>(group).SetValue(discard_padding_ns);
    }
  }

  std::vector<uint8_t> finish(double duration_ms) {
    close_cluster();
    cues_.Render(out_);
    seek_head_.IndexThis(cues_, segment_);
    const uint64_t end = out_.getFilePointer();
    seek_space_.ReplaceWith(seek_head_, out_, true);
    // The duration, now known, over the placeholder of the same size.
    duration_->SetValue(duration_ms);
    KaxInfo& info = GetChild<KaxInfo>(segment_);
    out_.setFilePointer(info.GetElementPosition());
    info.Render(out_);
    segment_.ForceSize(end - segment_.GetElementPosition() - segment_.HeadSize());
    segment_.OverwriteHead(out_);
    const uint8_t* bytes = out_.GetDataBuffer();
    return std::vector<uint8_t>(bytes, bytes + end);
  }

 private:
  void open_cluster(int64_t time_ns) {
    close_cluster();
    cluster_ = std::make_unique<KaxCluster>();
    cluster_->SetParent(segment_);
    cluster_->InitTimecode(uint64_t(time_ns / kTimecodeScale), kTimecodeScale);
  }

  KaxBlockBlob* add_blob(BlockBlobType type) {
    blobs_.push_back(std::make_unique<KaxBlockBlob>(type));
    KaxBlockBlob* blob = blobs_.back().get();
    blob->SetParent(*cluster_);
    cluster_->AddBlockBlob(blob);
    return blob;
  }

  void close_cluster() {
    if (!cluster_) return;
    cluster_->Render(out_, cues_);
    drop_cluster();
  }

  // The blobs own the blocks, so the cluster lets go of those before it is deleted (and deletes
  // the rest of its children, its timestamp among them, itself).
  void drop_cluster() {
    if (!cluster_) return;
    auto& children = cluster_->GetElementList();
    std::erase_if(children, [](const EbmlElement* e) {
      return dynamic_cast<const KaxSimpleBlock*>(e) || dynamic_cast<const KaxBlockGroup*>(e);
    });
    cluster_.reset();
    blobs_.clear();
    last_video_ = nullptr;
  }

  MemIOCallback out_;
  KaxSegment segment_;
  EbmlVoid seek_space_;
  KaxSeekHead seek_head_;
  KaxCues cues_;
  KaxDuration* duration_ = nullptr;
  KaxTrackEntry* video_track_ = nullptr;
  KaxTrackEntry* audio_track_ = nullptr;
  std::unique_ptr<KaxCluster> cluster_;
  std::vector<std::unique_ptr<KaxBlockBlob>> blobs_;
  KaxBlockBlob* last_video_ = nullptr;
};

// The sound: 16-bit source samples, resampled to 48 kHz float as needed, encoded 20 ms at a time.
class OpusTrack {
 public:
  explicit OpusTrack(SoundTrack sound) : sound_(std::move(sound)) {}
  ~OpusTrack() {
    if (encoder_) opus_encoder_destroy(encoder_);
    if (resampler_) src_delete(resampler_);
  }

  Status open() {
    int error = 0;
    encoder_ = opus_encoder_create(kOpusSampleRate, 1, OPUS_APPLICATION_AUDIO, &error);
    if (error != OPUS_OK) return Error{std::string("encode: opus: ") + opus_strerror(error)};
    opus_encoder_ctl(encoder_, OPUS_SET_BITRATE(kOpusBitrate));
    opus_encoder_ctl(encoder_, OPUS_GET_LOOKAHEAD(&pre_skip_));
    if (sound_.sample_rate != kOpusSampleRate) {
      resampler_ = src_new(SRC_SINC_MEDIUM_QUALITY, 1, &error);
      if (!resampler_) return Error{std::string("encode: libsamplerate: ") + src_strerror(error)};
    }
    return {};
  }

  int pre_skip() const { return pre_skip_; }
  std::vector<uint8_t> codec_private() const { return opus_head(1, pre_skip_, sound_.sample_rate); }

  // Packet `index` needs the resampled stream up to sample (index + 1)·960; the stream runs
  // on in silence past the end of the sound.
  Result<std::vector<uint8_t>> packet(int64_t index, size_t valid_samples = kOpusFrame) {
    const int64_t first = index * kOpusFrame;
    if (Status s = resample_until(first + kOpusFrame); !s.ok()) return s.error();
    std::vector<float> frame(kOpusFrame, 0.0f);
    const int64_t offset = first - resampled_start_;
    std::copy_n(resampled_.begin() + offset, std::min<size_t>(valid_samples, kOpusFrame), frame.begin());
    resampled_.erase(resampled_.begin(), resampled_.begin() + offset + kOpusFrame);
    resampled_start_ = first + kOpusFrame;
    std::vector<uint8_t> bytes(4000);
    const int length = opus_encode_float(encoder_, frame.data(), kOpusFrame, bytes.data(), opus_int32(bytes.size()));
    if (length < 0) return Error{std::string("encode: opus: ") + opus_strerror(length)};
    bytes.resize(size_t(length));
    return bytes;
  }

 private:
  Status resample_until(int64_t end) {
    while (resampled_start_ + int64_t(resampled_.size()) < end) {
      std::vector<float> in(kResampleChunk, 0.0f);
      const size_t available = source_next_ < sound_.samples.size() ? sound_.samples.size() - source_next_ : 0;
      const size_t take = std::min(available, kResampleChunk);
      if (take) src_short_to_float_array(sound_.samples.data() + source_next_, in.data(), int(take));
      source_next_ += kResampleChunk;
      if (!resampler_) {
        resampled_.insert(resampled_.end(), in.begin(), in.end());
        continue;
      }
      const double ratio = double(kOpusSampleRate) / sound_.sample_rate;
      std::vector<float> out(size_t(std::ceil(kResampleChunk * ratio)) + 64);
      SRC_DATA data{};
      data.data_in = in.data();
      data.input_frames = long(in.size());
      data.data_out = out.data();
      data.output_frames = long(out.size());
      data.src_ratio = ratio;
      while (data.input_frames > 0) {
        if (const int e = src_process(resampler_, &data); e != 0)
          return Error{std::string("encode: libsamplerate: ") + src_strerror(e)};
        resampled_.insert(resampled_.end(), out.begin(), out.begin() + data.output_frames_gen);
        data.data_in += data.input_frames_used;
        data.input_frames -= data.input_frames_used;
      }
    }
    return {};
  }

  SoundTrack sound_;
  OpusEncoder* encoder_ = nullptr;
  SRC_STATE* resampler_ = nullptr;
  int pre_skip_ = 0;
  size_t source_next_ = 0;       // the next source sample to resample
  std::deque<float> resampled_;  // 48 kHz samples not yet encoded
  int64_t resampled_start_ = 0;  // the index of resampled_.front() in the 48 kHz stream
};

struct WebmWriter::State {
  VideoOptions options;
  vpx_codec_ctx_t codec{};
  bool codec_open = false;
  vpx_image_t picture{};
  bool picture_allocated = false;
  vpx_rational timebase{1, 25};  // seconds per pts tick
  std::unique_ptr<OpusTrack> sound;
  std::unique_ptr<WebmMuxer> muxer;
  long frames = 0;
  int64_t audio_packets = 0;
  std::string error;  // sticky

  ~State() {
    if (codec_open) vpx_codec_destroy(&codec);
    if (picture_allocated) vpx_img_free(&picture);
  }

  int64_t frame_time_ns(long index) const {  // whole milliseconds, as the blocks store them
    return std::llround(double(index) * 1000.0 / options.fps) * kTimecodeScale;
  }

  Status open(std::optional<SoundTrack> track) {
    vpx_codec_iface_t* vp9 = vpx_codec_vp9_cx();
    vpx_codec_enc_cfg_t config;
    if (vpx_codec_enc_config_default(vp9, &config, 0) != VPX_CODEC_OK)
      return Error{"encode: vp9: no default configuration"};
    // fps as a fraction with millisecond precision: 29.97 → 1000/29970.
    const long thousandths = std::lround(options.fps * 1000.0);
    const long divisor = std::gcd(1000L, thousandths);
    timebase = {int(1000 / divisor), int(thousandths / divisor)};
    config.g_w = unsigned(options.width);
    config.g_h = unsigned(options.height);
    config.g_timebase = timebase;
    config.g_threads = 2;
    config.g_lag_in_frames = 0;  // realtime: each frame comes out as it goes in
    config.rc_end_usage = options.bitrate_kbps ? VPX_VBR : VPX_Q;
    if (options.bitrate_kbps) config.rc_target_bitrate = unsigned(options.bitrate_kbps);
    config.rc_min_quantizer = 0;
    config.rc_max_quantizer = 63;
    config.kf_mode = VPX_KF_AUTO;
    config.kf_min_dist = 0;
    config.kf_max_dist = unsigned(std::max(1.0, std::round(options.fps * kKeyFrameSeconds)));
    if (vpx_codec_enc_init(&codec, vp9, &config, 0) != VPX_CODEC_OK) return Error{vpx_error(codec, "cannot start")};
    codec_open = true;
    vpx_codec_control(&codec, VP8E_SET_CPUUSED, options.speed);
    if (!options.bitrate_kbps) vpx_codec_control(&codec, VP8E_SET_CQ_LEVEL, options.crf);
    vpx_codec_control(&codec, VP9E_SET_ROW_MT, 1);
    vpx_codec_control(&codec, VP9E_SET_TILE_COLUMNS, options.width >= 512 ? 1 : 0);
    vpx_codec_control(&codec, VP9E_SET_COLOR_SPACE, VPX_CS_BT_601);
    vpx_codec_control(&codec, VP9E_SET_COLOR_RANGE, VPX_CR_STUDIO_RANGE);
    if (!vpx_img_alloc(&picture, VPX_IMG_FMT_I420, unsigned(options.width), unsigned(options.height), 32))
      return Error{"encode: vp9: out of memory for a frame"};
    picture_allocated = true;

    std::vector<uint8_t> opus_private;
    uint64_t codec_delay_ns = 0;
    if (track) {
      if (track->sample_rate < 1) return Error{"encode: the sound track has no sample rate"};
      sound = std::make_unique<OpusTrack>(std::move(*track));
      if (Status s = sound->open(); !s.ok()) return s;
      opus_private = sound->codec_private();
      codec_delay_ns = uint64_t(sound->pre_skip()) * 1'000'000'000ull / kOpusSampleRate;
    }
    muxer = std::make_unique<WebmMuxer>(options, sound ? &opus_private : nullptr, codec_delay_ns);
    return {};
  }

  // Encodes `image` (nullptr flushes) and muxes what comes out.
  Status encode(const vpx_image_t* image, vpx_codec_pts_t pts) {
    if (vpx_codec_encode(&codec, image, pts, 1, 0, VPX_DL_REALTIME) != VPX_CODEC_OK)
      return Error{vpx_error(codec, "cannot encode a frame")};
    vpx_codec_iter_t iter = nullptr;
    while (const vpx_codec_cx_pkt_t* packet = vpx_codec_get_cx_data(&codec, &iter)) {
      if (packet->kind != VPX_CODEC_CX_FRAME_PKT) continue;
      const long index = long(packet->data.frame.pts);
      muxer->add_video(static_cast<const uint8_t*>(packet->data.frame.buf), packet->data.frame.sz, frame_time_ns(index),
                       (packet->data.frame.flags & VPX_FRAME_IS_KEY) != 0);
      // The sound up to the next frame follows its picture, so the file stays interleaved.
      if (Status s = add_audio_before(frame_time_ns(index + 1)); !s.ok()) return s;
    }
    return {};
  }

  Status add_audio_before(int64_t time_ns) {
    if (!sound) return {};
    while (audio_packets * kOpusFrameNs < time_ns) {
      auto bytes = sound->packet(audio_packets);
      if (!bytes.ok()) return bytes.error();
      muxer->add_audio(bytes->data(), bytes->size(), audio_packets * kOpusFrameNs, 0);
      ++audio_packets;
    }
    return {};
  }

  // The rest of the sound: as long as the video, plus the encoder's look-ahead, the last packet
  // marked with how much of it is padding.
  Status finish_audio() {
    if (!sound) return {};
    const int64_t samples = std::llround(double(frames) / options.fps * kOpusSampleRate) + sound->pre_skip();
    const int64_t packets = (samples + kOpusFrame - 1) / kOpusFrame;
    for (; audio_packets < packets; ++audio_packets) {
      const bool last = audio_packets == packets - 1;
      const size_t valid = last ? size_t(samples - audio_packets * kOpusFrame) : size_t(kOpusFrame);
      auto bytes = sound->packet(audio_packets, valid);
      if (!bytes.ok()) return bytes.error();
      const int64_t padding_ns = last ? int64_t(kOpusFrame - valid) * 1'000'000'000 / kOpusSampleRate : 0;
      muxer->add_audio(bytes->data(), bytes->size(), audio_packets * kOpusFrameNs, padding_ns);
    }
    return {};
  }
};

WebmWriter::WebmWriter(const VideoOptions& options, std::optional<SoundTrack> sound)
    : state_(std::make_unique<State>()) {
  state_->options = options;
  if (const auto issues = video_option_issues(options); !issues.empty()) {
    state_->error = "encode: webm: " + issues.front().first + " " + issues.front().second;
    return;
  }
  if (Status s = state_->open(std::move(sound)); !s.ok()) state_->error = s.error().message;
}

WebmWriter::~WebmWriter() = default;
WebmWriter::WebmWriter(WebmWriter&&) noexcept = default;
WebmWriter& WebmWriter::operator=(WebmWriter&&) noexcept = default;

long WebmWriter::frames() const {
  return state_ ? state_->frames : 0;
}

Status WebmWriter::add(const Image& frame) {
  State& s = *state_;
  if (!s.error.empty()) return Error{s.error};
  if (frame.width != s.options.width || frame.height != s.options.height ||
      frame.rgba.size() != size_t(frame.width) * size_t(frame.height) * 4) {
    s.error = "encode: webm: every frame must be " + std::to_string(s.options.width) + "×" +
              std::to_string(s.options.height) + ", got " + std::to_string(frame.width) + "×" +
              std::to_string(frame.height);
    return Error{s.error};
  }
  // Memory order R, G, B, A is libyuv's "ABGR"; BT.601 studio range, as the stream is marked.
  libyuv::ABGRToI420(frame.rgba.data(), frame.width * 4, s.picture.planes[VPX_PLANE_Y], s.picture.stride[VPX_PLANE_Y],
                     s.picture.planes[VPX_PLANE_U], s.picture.stride[VPX_PLANE_U], s.picture.planes[VPX_PLANE_V],
                     s.picture.stride[VPX_PLANE_V], frame.width, frame.height);
  if (Status st = s.encode(&s.picture, s.frames); !st.ok()) {
    s.error = st.error().message;
    return st;
  }
  ++s.frames;
  return {};
}

Result<std::vector<uint8_t>> WebmWriter::finish() {
  State& s = *state_;
  if (!s.error.empty()) return Error{s.error};
  if (s.frames == 0) return Error{"encode: webm: a video needs at least one frame"};
  if (Status st = s.encode(nullptr, -1); !st.ok()) return st.error();
  if (Status st = s.finish_audio(); !st.ok()) return st.error();
  s.error = "encode: webm: the writer is finished";
  return s.muxer->finish(double(s.frames) * 1000.0 / s.options.fps);
}

}  // namespace mien
