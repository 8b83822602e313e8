#include "mien/speech/recognizer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <pocketsphinx.h>
#include <sphinxbase/cmn.h>
#include <sphinxbase/err.h>
#include <sphinxbase/fe.h>
#include <sphinxbase/feat.h>
#include <sphinxbase/fsg_model.h>

#include "base/shared_library.hpp"
#include "mien/base/file_io.hpp"
#include "mien/speech/phone_sets.hpp"
#include "mien/speech/visemes.hpp"

namespace mien {
namespace {

// PocketSphinx (and SphinxBase, which it links) is opened the first time audio is recognised:
// linked, it and its LAPACK, BLAS and Fortran runtime were loaded by every start of `mien`.
#define MIEN_SPHINX_FUNCTIONS(X) \
  X(ps_seg_iter)                 \
  X(ps_seg_next)                 \
  X(ps_seg_word)                 \
  X(ps_seg_frames)               \
  X(ps_set_search)               \
  X(ps_start_utt)                \
  X(ps_end_utt)                  \
  X(ps_free)                     \
  X(ps_args)                     \
  X(ps_init)                     \
  X(ps_start_stream)             \
  X(ps_get_fe)                   \
  X(ps_get_feat)                 \
  X(ps_process_cep)              \
  X(ps_get_logmath)              \
  X(ps_set_fsg)                  \
  X(ps_get_hyp)                  \
  X(err_set_logfp)               \
  X(cmd_ln_parse_r)              \
  X(cmd_ln_free_r)               \
  X(fe_get_output_size)          \
  X(fe_process_frames)           \
  X(fe_start_utt)                \
  X(fe_end_utt)                  \
  X(cmn)                         \
  X(fsg_model_init)              \
  X(fsg_model_trans_add)         \
  X(fsg_model_word_add)          \
  X(fsg_model_null_trans_add)    \
  X(fsg_model_add_silence)       \
  X(fsg_model_free)              \
  X(logmath_log)
MIEN_LIBRARY_TABLE(SphinxApi, MIEN_SPHINX_FUNCTIONS);

const Result<const SphinxApi*>& sphinx_library() {
  return base::load_library<SphinxApi>("libpocketsphinx.so.3", "speech recognition");
}
// Only after PhoneRecognizer::open has loaded it.
const SphinxApi& sphinx() {
  return **sphinx_library();
}

constexpr const char* kFreeSearch = "_default";  // the -allphone search ps_init sets up
constexpr const char* kAlignSearch = "mien_align";
constexpr double kFrameSeconds = 0.01;  // PocketSphinx's 100 frames a second
// The search is fed a tenth of a second at a time, so progress can follow it. Pieces this small
// stay inside PocketSphinx's feature buffer, and their phones are those of the recording fed
// whole (bench/recognition_bench.cpp, 200 recognitions: the same scores to the tenth of a
// point); pieces of 25 frames or more overflow it and come out two frames early.
constexpr int32 kSearchPieceFrames = 10;
// Frame k is the 25.6 ms window from 10·k ms, and a phone's first frame is the first whose
// window (with the ±2 frames its delta features look at) takes in the new sound: the decoder
// starts phones early. Boundaries measured best 16 ms after the first frame's start, 3 ms past
// its window's centre (bench/recognition_bench.cpp on a 1 ms grid: 7.8 ms → 70.4% of frames,
// 15.8 ms → 71.7%, 19.8 ms → 71.1%).
constexpr double kFrameCentre = 0.0128 + 0.003;

double frame_time(int frame) {
  return frame <= 0 ? 0.0 : frame * kFrameSeconds + kFrameCentre;
}
constexpr double kSkipProbability = 1e-4;  // the cost of passing over a transcript phone
constexpr float kPauseProbability = 0.1f;
constexpr double kLeastPlaced =
    0.6;  // of the transcript's phones, for an alignment to count  // of a pause where the transcript allows one

struct Segment {
  std::string word;
  int first = 0, last = 0;  // frames, inclusive
};

bool is_filler(const std::string& word) {
  return word.empty() || word[0] == '<' || word[0] == '[' || word[0] == '+' || word == "SIL" || word == "(NULL)";
}

// The utterance's segments, in its own frames (each utterance is a stream of its own, so its
// frames count from 0).
std::vector<Segment> segments(ps_decoder_t* decoder) {
  std::vector<Segment> out;
  ps_seg_t* seg = sphinx().ps_seg_iter(decoder);
  for (; seg; seg = sphinx().ps_seg_next(seg)) {
    Segment s;
    const char* word = sphinx().ps_seg_word(seg);
    s.word = word ? word : "";
    sphinx().ps_seg_frames(seg, &s.first, &s.last);
    out.push_back(std::move(s));
  }
  return out;
}

// Adds [start, end) as `symbol`, merging a pause into the pause before it.
void push(std::vector<TimedPhoneme>& out, const std::string& symbol, double start, double end) {
  if (end <= start) return;
  if (!out.empty() && out.back().end < start) out.push_back({"", out.back().end, start});
  if (!out.empty() && symbol.empty() && out.back().symbol.empty()) {
    out.back().end = end;
    return;
  }
  out.push_back({symbol, start, end});
}

// Pauses too short to be a rest of the mouth are parts of the sounds around them: the hold
// before a plosive is its closure (the lips of a p shut during it), any other is the tail of
// the sound before it that the search gave to silence.
constexpr double kShortestRest = 0.12, kLongestClosure = 0.25;

bool is_plosive(const std::string& ipa) {
  static const char* const kPlosives[] = {"p", "b", "t", "d", "k", "ɡ", "g", "c", "ɟ", "q", "tʃ", "dʒ", "ts", "pf"};
  for (const char* p : kPlosives)
    if (ipa.rfind(p, 0) == 0) return true;
  return false;
}

void absorb_short_pauses(std::vector<TimedPhoneme>& phonemes) {
  std::vector<TimedPhoneme> out;
  for (size_t i = 0; i < phonemes.size(); ++i) {
    const TimedPhoneme& p = phonemes[i];
    const bool inner = i > 0 && i + 1 < phonemes.size();
    const double length = p.end - p.start;
    if (p.symbol.empty() && inner && !phonemes[i + 1].symbol.empty()) {
      if (is_plosive(phonemes[i + 1].symbol) && length < kLongestClosure) {
        phonemes[i + 1].start = p.start;
        continue;
      }
      if (length < kShortestRest && !out.empty() && !out.back().symbol.empty()) {
        out.back().end = p.end;
        continue;
      }
    }
    out.push_back(p);
  }
  phonemes = std::move(out);
}

// A recording whose loudest sample is below -60 dBFS holds no speech. Its features are all one
// floor, and normalised by their own mean they look like any sound at all, so it is not searched.
constexpr int kLoudestSilence = 33;
bool is_silent(const std::vector<int16_t>& samples) {
  for (const int16_t v : samples)
    if (std::abs(int(v)) > kLoudestSilence) return false;
  return true;
}

// Progress from `from` to `to` of the whole, for one of several steps.
constexpr double kStrictShare = 0.8, kSkipShare = 0.1;
RecognitionProgress part_of(const RecognitionProgress& whole, double from, double to) {
  if (!whole) return {};
  return [whole, from, to](double done) { whole(from + (to - from) * done); };
}

// A decoder of its own on the model (which PhoneRecognizer::open has checked is there).
Result<ps_decoder_t*> new_decoder() {
  const auto model = pocketsphinx_model_dir();
  const auto hmm = model / "en-us", phone_lm = model / "en-us-phone.lm.bin";
  const auto dictionary = default_data_dir() / "pocketsphinx-phones.dict";
  sphinx().err_set_logfp(nullptr);  // PocketSphinx logs every step to stderr otherwise
  // Measured on espeak-ng's speech (bench/recognition_bench.cpp, docs/performance.md): beams
  // this wide, or fast speech's path to its last phone is pruned away (the alignment is cheap
  // at any width); context-independent phones for free recognition, which made it a hundred
  // times faster than triphones; a light phone language model (-lw 0.2, -wip 5: 36% → 42% of
  // frames right); fillers (silence) only where the grammar puts them.
  std::vector<std::string> args = {"-hmm", hmm.string(), "-allphone", phone_lm.string(), "-dict", dictionary.string(),
                                   "-beam", "1e-300", "-pbeam", "1e-300", "-wbeam", "1e-280", "-lw", "0.2", "-wip", "5",
                                   "-allphone_ci", "yes", "-fsgusefiller", "no",
                                   // Every frame is kept: the voice-activity filter drops the
                                   // frames it takes for silence, and the times of the phones
                                   // after them move early by as much.
                                   "-remove_silence", "no"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  cmd_ln_t* config = sphinx().cmd_ln_parse_r(nullptr, sphinx().ps_args(), int32(argv.size()), argv.data(), FALSE);
  ps_decoder_t* decoder = config ? sphinx().ps_init(config) : nullptr;
  if (config) sphinx().cmd_ln_free_r(config);
  if (!decoder) return Error{"PocketSphinx could not load its model from " + model.string()};
  return decoder;
}

}  // namespace

std::filesystem::path pocketsphinx_model_dir() {
  if (const char* dir = std::getenv("MIEN_POCKETSPHINX_MODEL"); dir && *dir) return dir;
  return "/usr/share/pocketsphinx/model/en-us";
}

PhoneRecognizer& PhoneRecognizer::instance() {
  static PhoneRecognizer recognizer;
  return recognizer;
}

PhoneRecognizer::~PhoneRecognizer() {
  if (!decoder_) return;
  // 5prealpha's phone-loop search frees its last segment list only when it makes the next one,
  // never when it is freed: an empty utterance leaves it none to lose.
  if (sphinx().ps_set_search(decoder_, kFreeSearch) >= 0 && sphinx().ps_start_utt(decoder_) >= 0)
    sphinx().ps_end_utt(decoder_);
  sphinx().ps_free(decoder_);
}

Status PhoneRecognizer::open() {
  if (opened_) return open_error_.empty() ? Status() : Status(Error{open_error_});
  opened_ = true;
  const auto model = pocketsphinx_model_dir();
  const auto hmm = model / "en-us", phone_lm = model / "en-us-phone.lm.bin";
  const auto dictionary = default_data_dir() / "pocketsphinx-phones.dict";
  for (const auto& needed : {hmm / "mdef", phone_lm, dictionary})
    if (!std::filesystem::exists(needed)) {
      open_error_ = "speech recognition needs PocketSphinx's US English model (Debian package pocketsphinx-en-us): " +
                    needed.string() + " is missing";
      return Error{open_error_};
    }
  if (const auto& library = sphinx_library(); !library.ok()) {
    open_error_ = library.error().message;
    return library.error();
  }
  auto decoder = new_decoder();
  if (!decoder.ok()) {
    open_error_ = decoder.error().message;
    return decoder.error();
  }
  decoder_ = *decoder;
  return {};
}

Status PhoneRecognizer::available() {
  // Once loaded, the answer is known without waiting for a recognition that holds the decoder.
  if (ready_.load()) return {};
  std::lock_guard lock(mutex_);
  Status s = open();
  if (s.ok()) ready_ = true;
  return s;
}

Result<std::vector<int16_t>> PhoneRecognizer::prepare(const SoundTrack& audio) const {
  if (audio.sample_rate < 1) return Error{"the audio has no sample rate", ErrorCode::invalid_input};
  auto at_16k = resample(audio, kRecognitionSampleRate);
  if (!at_16k.ok()) return at_16k.error();
  return std::move(at_16k.value().samples);
}

Status PhoneRecognizer::decode(const std::vector<int16_t>& samples, const RecognitionProgress& progress) {
  // Each recording is a stream of its own: a stream carries its noise estimate, and its frame
  // count, from one utterance into the next, so a recording's phones would depend on the ones
  // recognised before it (issue #29: every recording after a process's first came out early).
  if (sphinx().ps_start_stream(decoder_) < 0) return Error{"PocketSphinx could not start a stream"};
  if (progress) progress(0.0);
  // The features of the whole recording first, normalised by its own mean: what PocketSphinx's
  // batch CMN does with an utterance given whole (fed in pieces, 5prealpha normalises with a
  // running mean that starts from the model's default and carries over from the utterance
  // before, and a first utterance that sounds unlike that default does not align at all). Then
  // the search, a piece at a time (kSearchPieceFrames), so that progress can follow it.
  fe_t* fe = sphinx().ps_get_fe(decoder_);
  feat_t* feat = sphinx().ps_get_feat(decoder_);
  const int32 dimensions = sphinx().fe_get_output_size(fe);
  size_t remaining = samples.size();
  int32 frames = 0;
  if (sphinx().fe_process_frames(fe, nullptr, &remaining, nullptr, &frames, nullptr) < 0)
    return Error{"PocketSphinx could not measure the audio"};
  std::vector<mfcc_t> storage(size_t(frames + 1) * size_t(dimensions));
  std::vector<mfcc_t*> cepstra(size_t(frames + 1));
  for (size_t f = 0; f < cepstra.size(); ++f) cepstra[f] = storage.data() + f * size_t(dimensions);
  const int16* raw = samples.data();
  remaining = samples.size();
  int32 made = frames, tail = 0;
  if (sphinx().fe_start_utt(fe) < 0 ||
      sphinx().fe_process_frames(fe, &raw, &remaining, cepstra.data(), &made, nullptr) < 0 ||
      sphinx().fe_end_utt(fe, cepstra[size_t(made)], &tail) < 0)
    return Error{"PocketSphinx could not process the audio"};
  made += tail;
  if (feat->cmn != CMN_NONE && made > 0) sphinx().cmn(feat->cmn_struct, cepstra.data(), feat->varnorm, made);
  const cmn_type_t normalised_by = feat->cmn;
  feat->cmn = CMN_NONE;  // already done, over the whole recording
  bool processed = sphinx().ps_start_utt(decoder_) >= 0;
  for (int32 at = 0; processed && at < made; at += kSearchPieceFrames) {
    const int32 piece = std::min(kSearchPieceFrames, made - at);
    processed = sphinx().ps_process_cep(decoder_, cepstra.data() + at, piece, FALSE, FALSE) >= 0;
    if (progress) progress(double(at + piece) / double(made));
  }
  const bool ended = sphinx().ps_end_utt(decoder_) >= 0;
  feat->cmn = normalised_by;
  if (!ended || !processed) return Error{"PocketSphinx could not process the audio"};
  if (progress) progress(1.0);
  return {};
}

Result<RecognizedSpeech> PhoneRecognizer::recognize(const SoundTrack& audio, const RecognitionProgress& progress) {
  std::lock_guard lock(mutex_);
  if (Status s = open(); !s.ok()) return s.error();
  const auto sets = PhoneSets::shared();
  if (!sets) return Error{"the phone tables (phone-sets.json) did not load"};
  auto samples = prepare(audio);
  if (!samples.ok()) return samples.error();
  RecognizedSpeech out;
  out.method = "recognised";
  out.seconds = audio.seconds();
  if (is_silent(*samples)) {
    if (progress) progress(1.0);
    if (out.seconds > 0) out.phonemes.push_back({"", 0.0, out.seconds});
    return out;
  }
  if (sphinx().ps_set_search(decoder_, kFreeSearch) < 0) return Error{"PocketSphinx has no phone search"};
  if (Status s = decode(*samples, progress); !s.ok()) return s.error();
  for (const Segment& s : segments(decoder_)) {
    const auto ipa = is_filler(s.word) ? std::optional<std::string>("") : sets->arpabet_to_ipa(s.word);
    push(out.phonemes, ipa.value_or(""), frame_time(s.first), std::min(out.seconds, frame_time(s.last + 1)));
  }
  if (!out.phonemes.empty() && out.phonemes.back().end < out.seconds)
    push(out.phonemes, "", out.phonemes.back().end, out.seconds);
  absorb_short_pauses(out.phonemes);
  return out;
}

// One alignment pass over `chain` (each phone with the transcript phoneme it came from). With
// `skips`, any phone may be passed over at a cost, for speech that leaves sounds out; the
// phones found are then matched to the chain in order.
Result<std::optional<RecognizedSpeech>> PhoneRecognizer::align_pass(
    const std::vector<int16_t>& samples, double seconds, const std::vector<std::pair<std::string, size_t>>& chain,
    const std::vector<int>& pauses, const std::vector<std::string>& phonemes, bool skips,
    const RecognitionProgress& progress) {
  logmath_t* logmath = sphinx().ps_get_logmath(decoder_);
  fsg_model_t* grammar = sphinx().fsg_model_init(kAlignSearch, logmath, 1.0f, int32(chain.size() + 1));
  grammar->start_state = 0;
  grammar->final_state = int32(chain.size());
  for (size_t k = 0; k < chain.size(); ++k) {
    sphinx().fsg_model_trans_add(grammar, int32(k), int32(k + 1), 0,
                                 sphinx().fsg_model_word_add(grammar, chain[k].first.c_str()));
    if (skips)
      sphinx().fsg_model_null_trans_add(grammar, int32(k), int32(k + 1),
                                        sphinx().logmath_log(logmath, kSkipProbability));
  }
  // Silence only where a pause may be: let anywhere, the search pads fast speech with silence
  // and squeezes its sounds to their shortest.
  for (const int state : pauses) sphinx().fsg_model_add_silence(grammar, "<sil>", state, kPauseProbability);
  const bool set =
      sphinx().ps_set_fsg(decoder_, kAlignSearch, grammar) >= 0 && sphinx().ps_set_search(decoder_, kAlignSearch) >= 0;
  sphinx().fsg_model_free(grammar);
  if (!set) return Error{"PocketSphinx could not take the transcript's grammar"};
  const Status decoded = decode(samples, progress);
  int32 score = 0;
  const char* hypothesis = decoded.ok() ? sphinx().ps_get_hyp(decoder_, &score) : nullptr;
  const std::vector<Segment> found = hypothesis ? segments(decoder_) : std::vector<Segment>{};
  sphinx().ps_set_search(decoder_, kFreeSearch);
  if (!decoded.ok()) return decoded.error();
  if (!hypothesis) return std::optional<RecognizedSpeech>();
  // Which chain position each phone found stands for: in order, passing over skipped ones.
  std::vector<size_t> position;
  size_t next = 0;
  for (const Segment& s : found) {
    if (is_filler(s.word)) continue;
    while (next < chain.size() && chain[next].first != s.word) {
      if (!skips) return std::optional<RecognizedSpeech>();
      ++next;
    }
    if (next == chain.size()) return std::optional<RecognizedSpeech>();
    position.push_back(next++);
  }
  if (!skips && position.size() != chain.size()) return std::optional<RecognizedSpeech>();
  // Passing over a few sounds is speech; passing over most is another text.
  if (double(position.size()) < kLeastPlaced * double(chain.size())) return std::optional<RecognizedSpeech>();
  RecognizedSpeech out;
  out.method = "aligned";
  out.seconds = seconds;
  size_t k = 0;
  size_t previous_owner = SIZE_MAX;
  for (const Segment& s : found) {
    const double start = frame_time(s.first), end = std::min(seconds, frame_time(s.last + 1));
    if (is_filler(s.word)) {
      push(out.phonemes, "", start, end);
      previous_owner = SIZE_MAX;
      continue;
    }
    const size_t owner = chain[position[k++]].second;
    // A phoneme that became several phones is one phoneme again, over all of them.
    if (owner == previous_owner && !out.phonemes.empty())
      out.phonemes.back().end = end;
    else
      push(out.phonemes, phonemes[owner], start, end);
    previous_owner = owner;
  }
  if (!out.phonemes.empty() && out.phonemes.back().end < seconds)
    push(out.phonemes, "", out.phonemes.back().end, seconds);
  absorb_short_pauses(out.phonemes);
  return std::optional<RecognizedSpeech>(std::move(out));
}

Result<RecognizedSpeech> PhoneRecognizer::align(const SoundTrack& audio, const std::vector<std::string>& phonemes,
                                                const RecognitionProgress& progress) {
  const auto sets = PhoneSets::shared();
  const auto table = PhonemeVisemeTable::load(default_phoneme_table_path());
  if (!sets || !table.ok()) return Error{"the phone tables (phone-sets.json, phoneme-visemes.json) did not load"};
  // The chain: each transcript phoneme as its nearest English phones, remembering whose they are,
  // and the states where a pause may fall (before the first, after the last, and where the
  // transcript has one).
  std::vector<std::pair<std::string, size_t>> chain;
  std::vector<int> pauses = {0};
  for (size_t i = 0; i < phonemes.size(); ++i) {
    if (phonemes[i].empty()) {
      if (pauses.back() != int(chain.size())) pauses.push_back(int(chain.size()));
      continue;
    }
    for (const std::string& phone : sets->ipa_to_arpabet(phonemes[i], *table)) chain.emplace_back(phone, i);
  }
  if (pauses.back() != int(chain.size())) pauses.push_back(int(chain.size()));
  std::string note = "the transcript has no phonemes to align";
  if (!chain.empty()) {
    std::unique_lock lock(mutex_);
    if (Status s = open(); !s.ok()) return s.error();
    auto samples = prepare(audio);
    if (!samples.ok()) return samples.error();
    if (is_silent(*samples)) {
      lock.unlock();
      auto quiet = recognize(audio, progress);
      if (quiet.ok()) quiet.value().note = "the audio is silent";
      return quiet;
    }
    // Strictly first; then letting phones be passed over, for speech that drops some. Most
    // alignments take the first pass, so it has most of the progress; the rest is for the
    // second and for recognising freely when neither fits.
    for (const bool skips : {false, true}) {
      const double from = skips ? kStrictShare : 0.0, to = skips ? kStrictShare + kSkipShare : kStrictShare;
      auto pass = align_pass(*samples, audio.seconds(), chain, pauses, phonemes, skips, part_of(progress, from, to));
      if (!pass.ok()) return pass.error();
      if (*pass) {
        if (progress) progress(1.0);
        return std::move(**pass);
      }
    }
    note = "the audio did not fit the transcript's " + std::to_string(phonemes.size()) + " phonemes";
  }
  auto free = recognize(audio, chain.empty() ? progress : part_of(progress, kStrictShare + kSkipShare, 1.0));
  if (free.ok()) free.value().note = note;
  return free;
}

// ---- streams ----------------------------------------------------------------------------------

namespace {

// Decoders free for streams. Each holds its own copy of the model (5prealpha shares none between
// decoders); a pooled one is clean: no utterance open, its CMN as the model set it.
struct DecoderPool {
  std::mutex mutex;
  std::vector<ps_decoder_t*> free;
  ~DecoderPool() {
    for (ps_decoder_t* d : free) {
      if (sphinx().ps_start_utt(d) >= 0) sphinx().ps_end_utt(d);  // (see ~PhoneRecognizer)
      sphinx().ps_free(d);
    }
  }
};
DecoderPool& decoder_pool() {
  static DecoderPool pool;
  return pool;
}
constexpr size_t kMostPooledDecoders = 8;

constexpr int kFrameShiftSamples = 160;  // 10 ms at 16 kHz
// The running mean forgets with a time constant of this many frames (5 s), and starts as the
// model's own mean weighted as this many frames heard (a second).
constexpr double kMeanWindowFrames = 500.0, kMeanPriorFrames = 100.0;
// PocketSphinx's utterance is ended and another begun every this many frames (20 s): the phone
// loop's history grows with every frame of an utterance.
constexpr int64_t kSettleFrames = 2000;

}  // namespace

Result<std::unique_ptr<StreamingRecognizer>> StreamingRecognizer::open() {
  if (Status s = PhoneRecognizer::instance().available(); !s.ok()) return s.error();
  ps_decoder_t* decoder = nullptr;
  {
    DecoderPool& pool = decoder_pool();
    std::lock_guard lock(pool.mutex);
    if (!pool.free.empty()) {
      decoder = pool.free.back();
      pool.free.pop_back();
    }
  }
  if (!decoder) {
    auto made = new_decoder();
    if (!made.ok()) return made.error();
    decoder = *made;
  }
  return std::unique_ptr<StreamingRecognizer>(new StreamingRecognizer(decoder));
}

size_t StreamingRecognizer::pooled() {
  DecoderPool& pool = decoder_pool();
  std::lock_guard lock(pool.mutex);
  return pool.free.size();
}

StreamingRecognizer::StreamingRecognizer(ps_decoder_s* decoder) : decoder_(decoder) {}

StreamingRecognizer::~StreamingRecognizer() {
  if (started_) {
    sphinx().ps_end_utt(decoder_);
    sphinx().ps_get_feat(decoder_)->cmn = cmn_type_t(saved_cmn_);
  }
  DecoderPool& pool = decoder_pool();
  std::lock_guard lock(pool.mutex);
  if (pool.free.size() < kMostPooledDecoders) {
    pool.free.push_back(decoder_);
  } else {
    if (sphinx().ps_start_utt(decoder_) >= 0) sphinx().ps_end_utt(decoder_);
    sphinx().ps_free(decoder_);
  }
}

Status StreamingRecognizer::start() {
  feat_t* feat = sphinx().ps_get_feat(decoder_);
  const int32 dimensions = sphinx().fe_get_output_size(sphinx().ps_get_fe(decoder_));
  mean_.assign(size_t(dimensions), 0.0f);
  if (feat->cmn_struct && feat->cmn_struct->cmn_mean)
    for (int32 d = 0; d < dimensions && d < feat->cmn_struct->veclen; ++d)
      mean_[size_t(d)] = feat->cmn_struct->cmn_mean[d];
  sum_.assign(size_t(dimensions), 0.0f);
  for (int32 d = 0; d < dimensions; ++d) sum_[size_t(d)] = mean_[size_t(d)] * float(kMeanPriorFrames);
  counted_ = kMeanPriorFrames;
  if (sphinx().ps_set_search(decoder_, kFreeSearch) < 0) return Error{"PocketSphinx has no phone search"};
  if (sphinx().ps_start_stream(decoder_) < 0 || sphinx().ps_start_utt(decoder_) < 0 ||
      sphinx().fe_start_utt(sphinx().ps_get_fe(decoder_)) < 0)
    return Error{"PocketSphinx could not start a stream"};
  saved_cmn_ = int(feat->cmn);
  feat->cmn = CMN_NONE;  // normalised here, frame by frame
  started_ = true;
  return {};
}

Status StreamingRecognizer::feed(std::span<const int16_t> samples) {
  if (!started_ && frames_ > 0) return Error{"the recogniser's speech has finished"};
  if (!started_)
    if (Status s = start(); !s.ok()) return s;
  fe_t* fe = sphinx().ps_get_fe(decoder_);
  const size_t dimensions = mean_.size();
  size_t remaining = samples.size();
  int32 count = 0;
  if (sphinx().fe_process_frames(fe, nullptr, &remaining, nullptr, &count, nullptr) < 0)
    return Error{"PocketSphinx could not measure the audio"};
  std::vector<mfcc_t> storage(size_t(count + 1) * dimensions);
  std::vector<mfcc_t*> rows(size_t(count + 1));
  for (size_t f = 0; f < rows.size(); ++f) rows[f] = storage.data() + f * dimensions;
  const int16* raw = samples.data();
  remaining = samples.size();
  int32 made = count;
  if (sphinx().fe_process_frames(fe, &raw, &remaining, rows.data(), &made, nullptr) < 0)
    return Error{"PocketSphinx could not process the audio"};
  for (const int16_t v : samples) {
    loudest_ = std::max(loudest_, std::abs(int(v)));
    if (++block_fill_ == kFrameShiftSamples) {
      quiet_.push_back(loudest_ <= kLoudestSilence);
      loudest_ = 0;
      block_fill_ = 0;
    }
  }
  // What the front end holds for the next frame, kept to give it again after settle().
  unframed_.insert(unframed_.end(), samples.begin(), samples.end());
  const size_t consumed = std::min(unframed_.size(), size_t(made) * kFrameShiftSamples);
  unframed_.erase(unframed_.begin(), unframed_.begin() + std::ptrdiff_t(consumed));
  // Each frame less the mean of those before it (and itself), which forgets slowly.
  const size_t first = cepstra_.size() / dimensions;
  cepstra_.resize(cepstra_.size() + size_t(made) * dimensions);
  const double keep = 1.0 - 1.0 / kMeanWindowFrames;
  for (int32 f = 0; f < made; ++f) {
    mfcc_t* row = rows[size_t(f)];
    for (size_t d = 0; d < dimensions; ++d) sum_[d] = float(sum_[d] * keep + row[d]);
    counted_ = counted_ * keep + 1.0;
    float* out = cepstra_.data() + (first + size_t(f)) * dimensions;
    for (size_t d = 0; d < dimensions; ++d) out[d] = row[d] - float(sum_[d] / counted_);
  }
  frames_ += made;
  if (Status s = search(0, int(cepstra_.size() / dimensions)); !s.ok()) return s;
  if (frames_ - utterance_first_ >= kSettleFrames) return settle();
  return {};
}

Status StreamingRecognizer::search(int first, int count) {
  const size_t dimensions = mean_.size();
  std::vector<mfcc_t*> rows(static_cast<size_t>(count));
  for (int f = 0; f < count; ++f) rows[size_t(f)] = cepstra_.data() + size_t(first + f) * dimensions;
  // In pieces that stay inside PocketSphinx's feature buffer (kSearchPieceFrames).
  for (int at = 0; at < count; at += kSearchPieceFrames) {
    const int piece = std::min(int(kSearchPieceFrames), count - at);
    if (sphinx().ps_process_cep(decoder_, rows.data() + at, piece, FALSE, FALSE) < 0)
      return Error{"PocketSphinx could not process the audio"};
  }
  cepstra_.erase(cepstra_.begin() + std::ptrdiff_t(size_t(first) * dimensions),
                 cepstra_.begin() + std::ptrdiff_t(size_t(first + count) * dimensions));
  return {};
}

namespace {

// The phones of the decoder's utterance so far, from `offset` seconds, appended to `out`.
void append_phones(ps_decoder_t* decoder, const PhoneSets& sets, double offset, double until,
                   std::vector<TimedPhoneme>& out) {
  for (const Segment& s : segments(decoder)) {
    const auto ipa = is_filler(s.word) ? std::optional<std::string>("") : sets.arpabet_to_ipa(s.word);
    const double start = offset + frame_time(s.first), end = std::min(until, offset + frame_time(s.last + 1));
    push(out, ipa.value_or(""), start, end);
  }
}

}  // namespace

Status StreamingRecognizer::settle() {
  const auto sets = PhoneSets::shared();
  if (!sets) return Error{"the phone tables (phone-sets.json) did not load"};
  if (sphinx().ps_end_utt(decoder_) < 0) return Error{"PocketSphinx could not end an utterance"};
  append_phones(decoder_, *sets, double(utterance_first_) * kFrameSeconds, heard(), settled_);
  utterance_first_ = frames_;
  fe_t* fe = sphinx().ps_get_fe(decoder_);
  if (sphinx().ps_start_utt(decoder_) < 0 || sphinx().fe_start_utt(fe) < 0)
    return Error{"PocketSphinx could not start an utterance"};
  // The samples the front end had begun on, given again to the fresh one.
  std::vector<int16_t> again;
  again.swap(unframed_);
  return again.empty() ? Status() : feed(again);
}

Result<std::vector<TimedPhoneme>> StreamingRecognizer::phonemes() {
  std::vector<TimedPhoneme> out = settled_;
  if (started_) {
    const auto sets = PhoneSets::shared();
    if (!sets) return Error{"the phone tables (phone-sets.json) did not load"};
    append_phones(decoder_, *sets, double(utterance_first_) * kFrameSeconds, heard(), out);
  }
  // Phones found in silence are pauses.
  std::vector<TimedPhoneme> heard;
  for (const TimedPhoneme& p : out) {
    size_t quiet = 0, frames = 0;
    for (size_t f = size_t(std::max(0.0, p.start) * 100); f < quiet_.size() && f < size_t(p.end * 100); ++f)
      ++frames, quiet += quiet_[f];
    const bool silent = !p.symbol.empty() && frames > 0 && quiet * 5 >= frames * 4;
    push(heard, silent ? "" : p.symbol, p.start, p.end);
  }
  absorb_short_pauses(heard);
  return heard;
}

Status StreamingRecognizer::finish() {
  if (!started_) return {};
  fe_t* fe = sphinx().ps_get_fe(decoder_);
  const size_t dimensions = mean_.size();
  std::vector<mfcc_t> last(dimensions);
  int32 tail = 0;
  if (sphinx().fe_end_utt(fe, last.data(), &tail) < 0) return Error{"PocketSphinx could not process the audio"};
  if (tail > 0) {
    for (size_t d = 0; d < dimensions; ++d) last[d] -= float(sum_[d] / counted_);
    cepstra_.insert(cepstra_.end(), last.begin(), last.end());
    frames_ += tail;
    if (Status s = search(0, int(cepstra_.size() / dimensions)); !s.ok()) return s;
  }
  const auto sets = PhoneSets::shared();
  if (!sets) return Error{"the phone tables (phone-sets.json) did not load"};
  const bool ended = sphinx().ps_end_utt(decoder_) >= 0;
  sphinx().ps_get_feat(decoder_)->cmn = cmn_type_t(saved_cmn_);
  started_ = false;
  if (!ended) return Error{"PocketSphinx could not end an utterance"};
  append_phones(decoder_, *sets, double(utterance_first_) * kFrameSeconds, heard(), settled_);
  unframed_.clear();
  quiet_.push_back(loudest_ <= kLoudestSilence);
  return {};
}

}  // namespace mien
