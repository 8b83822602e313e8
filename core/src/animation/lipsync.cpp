#include "mien/animation/lipsync.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <mutex>

#include <nlohmann/json.hpp>

#include "mien/model/parameters.hpp"

namespace mien {
namespace {

using nlohmann::json;

// Durations of the parts of a phoneme that splits into `n` visemes: a diphthong's first target
// holds longer (60/40, as Rhubarb Lip Sync splits them); longer clusters split evenly.
std::vector<double> part_shares(size_t n) {
  if (n == 2) return {0.6, 0.4};
  return std::vector<double>(n, 1.0 / double(n));
}

// The visemes of vowels (and of the vowel parts of diphthongs).
bool is_vowel(std::string_view viseme) {
  return viseme == "aa" || viseme == "E" || viseme == "ih" || viseme == "oh" || viseme == "ou";
}

double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

}  // namespace

// ---- the speech rig ---------------------------------------------------------------------------

Result<std::shared_ptr<const LipSync>> LipSync::load(const FaceModel& model, const std::filesystem::path& data_dir) {
  auto lipsync = std::make_shared<LipSync>();
  lipsync->model_ = &model;
  lipsync->jaw_ = model.find_parameter("jawangle");
  auto visemes = ExpressionLibrary::load_visemes(data_dir / "visemes.json", model);
  if (!visemes.ok()) return visemes.error();
  lipsync->visemes_ = std::move(visemes).value();
  auto table = PhonemeVisemeTable::load(data_dir / "phoneme-visemes.json");
  if (!table.ok()) return table.error();
  lipsync->table_ = std::move(table).value();
  if (!lipsync->visemes_.find(lipsync->table_.unknown_viseme()))
    return Error{"phoneme-visemes.json: its 'unknown' viseme is not in visemes.json"};

  auto doc = read_json_file(data_dir / "visemes.json");
  if (!doc.ok()) return doc.error();
  const std::string where = (data_dir / "visemes.json").string();
  try {
    for (const auto& [name, mode] : doc->at("layer").items()) {
      if (name == "about") continue;
      const int p = model.find_parameter(name);
      if (p < 0) return Error{where + ": layer: unknown parameter '" + name + "'"};
      const std::string m = mode.get<std::string>();
      if (m != "override" && m != "add") return Error{where + ": layer: '" + name + "' must be override or add"};
      lipsync->layered_.push_back(size_t(p));
      lipsync->modes_.push_back(m == "add" ? LayerMode::add_offset : LayerMode::override_value);
    }
    const json& co = doc->at("coarticulation");
    lipsync->spread_ = co.at("spread_seconds").get<double>();
    lipsync->own_factor_ = co.at("own_factor").get<double>();
    for (const Expression& v : lipsync->visemes_.expressions()) {
      const json& entry = co.at("visemes").at(v.name);
      Dominance d;
      d.alpha = entry.at("alpha").get<double>();
      d.closure = entry.value("closure", false);
      d.owns.assign(model.parameters.size(), false);
      for (const auto& owned : entry.at("own")) {
        const int p = model.find_parameter(owned.get<std::string>());
        if (p < 0) return Error{where + ": " + v.name + " owns unknown parameter " + owned.dump()};
        d.owns[size_t(p)] = true;
      }
      lipsync->dominance_.push_back(std::move(d));
    }
  } catch (const json::exception& e) {
    return Error{where + ": " + e.what()};
  }
  // Every parameter a viseme moves must be layered, or speech would leave it behind.
  const ParameterValues& rest = lipsync->visemes_.neutral().values;
  for (const Expression& v : lipsync->visemes_.expressions())
    for (size_t p = 0; p < rest.size(); ++p)
      if (v.values[p] != rest[p] &&
          std::find(lipsync->layered_.begin(), lipsync->layered_.end(), p) == lipsync->layered_.end())
        return Error{where + ": viseme " + v.name + " moves " + model.parameters[p].name + ", which 'layer' lacks"};
  for (const Expression& v : lipsync->visemes_.expressions()) lipsync->targets_.push_back(v.values);

  // A face with its own viseme shapes (an avatar's viseme_aa, …, as parameters: mien/io/avatar.hpp)
  // speaks through them: the same co-articulation blends the shapes' weights (normalised
  // dominance), and the mouth parameters are left to the key frames, so that the shapes the
  // mouth parameters drive (ARKit's jawOpen, …) do not move the mouth a second time.
  std::vector<size_t> shapes;
  for (const Expression& v : lipsync->visemes_.expressions())
    for (const VisemeShape& vs : kVisemeShapes)
      if (vs.viseme == v.name)
        if (const int p = model.find_parameter(vs.shape); p >= 0) shapes.push_back(size_t(p));
  if (shapes.size() == lipsync->targets_.size()) {
    for (size_t i = 0; i < shapes.size(); ++i)
      for (size_t j = 0; j < shapes.size(); ++j) lipsync->targets_[i][shapes[j]] = i == j ? 1.0 : 0.0;
    for (Dominance& d : lipsync->dominance_) {
      // One weighting for every shape, so that the weights sum to 1: a viseme that owns an
      // articulator (or closes the lips) weighs as it does for the parameters it owns.
      bool owns = d.closure;
      for (size_t p : lipsync->layered_) owns = owns || d.owns[p];
      for (size_t p : shapes) d.owns[p] = owns;
    }
    lipsync->layered_ = shapes;
    lipsync->modes_.assign(shapes.size(), LayerMode::override_value);
  }
  return std::shared_ptr<const LipSync>(std::move(lipsync));
}

std::shared_ptr<const LipSync> LipSync::shared(const FaceModel& model) {
  return model.derived.get<LipSync>([&]() -> std::shared_ptr<const LipSync> {
    auto result = load(model, default_data_dir());
    return result.ok() ? *result : nullptr;
  });
}

std::vector<VisemeSpan> LipSync::viseme_spans(const std::vector<TimedPhoneme>& phonemes,
                                              std::vector<std::string>* unknown) const {
  std::vector<VisemeSpan> spans;
  auto push = [&](const std::string& viseme, const std::string& phoneme, double start, double end) {
    if (end <= start) return;
    if (!spans.empty() && spans.back().viseme == viseme && spans.back().phoneme.empty() == phoneme.empty()) {
      spans.back().end = end;  // one shape held across both
      if (!phoneme.empty()) spans.back().phoneme += phoneme;
      spans.back().last_start = start;
      return;
    }
    spans.push_back({viseme, phoneme, start, end, start});
  };
  for (const TimedPhoneme& p : phonemes) {
    // "(en)" and the like mark a switch of language, not a sound: the previous shape holds.
    if (p.symbol.size() > 2 && p.symbol.front() == '(' && p.symbol.back() == ')') {
      if (!spans.empty()) spans.back().end = std::max(spans.back().end, p.end);
      continue;
    }
    if (p.symbol.empty()) {
      push("sil", "", p.start, p.end);
      continue;
    }
    // A source that gave the shape itself (Rhubarb, a viseme timeline).
    if (!p.viseme.empty() && visemes_.find(p.viseme)) {
      push(p.viseme, p.symbol, p.start, p.end);
      continue;
    }
    const PhonemeVisemeTable::Mapping m = table_.map(p.symbol);
    if (unknown) unknown->insert(unknown->end(), m.unknown.begin(), m.unknown.end());
    const std::vector<double> shares = part_shares(m.visemes.size());
    double t = p.start;
    for (size_t k = 0; k < m.visemes.size(); ++k) {
      const double end = k + 1 == m.visemes.size() ? p.end : t + shares[k] * (p.end - p.start);
      push(m.visemes[k], p.symbol, t, end);
      t = end;
    }
  }
  return spans;
}

// ---- co-articulation ------------------------------------------------------------------------
//
// Key times: one key at the centre of every span; a closure viseme (PP, FF) instead holds its
// shape from `lead` before its sound to 70% of the way through it; a pause longer than two
// frames rests at sil from 0.1 s (or a third of it) after its start to as long before its end.
// Key values: the dominance blend  M_p(t) = Σ_j D_jp(t) V_jp / Σ_j D_jp(t), with
//   D_jp(t) = α_j · (owns(j, p) ? own_factor : 1) · exp(−max(0, |t − c_j| − h_j) / spread)
// (c_j the span's centre, h_j half its length); a closure key takes its owned values exactly.
// Keys nearer than one frame merge (closure > clip end > pause > other; equals average), so no
// shape is shorter than a frame. Last, a consonant's jaw is capped by its neighbouring vowels'.

ClipMouth LipSync::mouth(const SpeechClip& clip, double fps) const {
  ClipMouth out;
  out.start_frame = clip.start_frame;
  out.end_frame = clip.end_frame(fps);
  out.visemes = viseme_spans(clip.phonemes, &out.unknown_symbols);
  const double frame = 1.0 / fps;
  const size_t n = model_->parameters.size();

  struct SpanInfo {
    size_t viseme;
    double centre, half;
  };
  std::vector<SpanInfo> info;
  for (const VisemeSpan& s : out.visemes) {
    const auto& list = visemes_.expressions();
    size_t index = 0;
    for (size_t i = 0; i < list.size(); ++i)
      if (list[i].name == s.viseme) index = i;
    info.push_back({index, 0.5 * (s.start + s.end), 0.5 * (s.end - s.start)});
  }
  auto blend_at = [&](double t) {
    ParameterValues value(n, 0.0), weight(n, 0.0);
    for (size_t j = 0; j < info.size(); ++j) {
      const double distance = std::max(0.0, std::abs(t - info[j].centre) - info[j].half);
      if (distance > 12.0 * spread_) continue;
      const Dominance& d = dominance_[info[j].viseme];
      const ParameterValues& v = targets_[info[j].viseme];
      const double falloff = std::exp(-distance / spread_);
      for (size_t p : layered_) {
        const double w = d.alpha * (d.owns[p] ? own_factor_ : 1.0) * falloff;
        value[p] += w * v[p];
        weight[p] += w;
      }
    }
    const ParameterValues& rest = targets_.front();
    for (size_t p : layered_) value[p] = weight[p] > 0 ? value[p] / weight[p] : rest[p];
    return value;
  };

  // When keys nearer than a frame merge, the higher rank survives; equal ranks average.
  enum Rank { ordinary = 0, pause = 1, clip_end = 2, closure = 3 };
  struct PendingKey {
    double time;
    ParameterValues values;
    Rank rank;
    bool vowel = false;
  };
  std::vector<PendingKey> keys;
  const ParameterValues& rest = targets_.front();
  keys.push_back({0.0, rest, clip_end});
  for (size_t j = 0; j < out.visemes.size(); ++j) {
    const VisemeSpan& s = out.visemes[j];
    const Dominance& d = dominance_[info[j].viseme];
    const ParameterValues& target = targets_[info[j].viseme];
    const double length = s.end - s.start;
    if (s.viseme == "sil") {
      if (length > 2.0 * frame) {
        const double in = std::min(0.1, length / 3.0);
        keys.push_back({s.start + in, rest, pause});
        keys.push_back({s.end - in, rest, pause});
      } else {
        keys.push_back({info[j].centre, blend_at(info[j].centre), ordinary});
      }
      continue;
    }
    if (d.closure) {
      // Rhubarb Lip Sync's rule: the lips close 40–120 ms before a bilabial sounds. Here one
      // frame ahead, within those bounds, but at least a frame after the previous shape's key so
      // that shape (a vowel) keeps its own key; the hold ends 70% into the sound, a frame before
      // the next shape's key. A closure too short to hold is one key at the sound's start.
      double lead = std::clamp(frame, 0.04, 0.12);
      if (j > 0) lead = std::min(lead, std::max(0.0, s.start - info[j - 1].centre - frame));
      lead = std::min(lead, s.start);
      const double onset = s.start - lead;
      double release = s.last_start + 0.7 * (s.end - s.last_start);
      if (j + 1 < out.visemes.size()) release = std::min(release, info[j + 1].centre - frame);
      std::vector<double> times = {onset, release};
      if (release - onset < frame) times = {s.start};
      for (double t : times) {
        ParameterValues v = blend_at(t);
        for (size_t p : layered_)
          if (d.owns[p]) v[p] = target[p];
        keys.push_back({t, std::move(v), closure});
      }
      continue;
    }
    keys.push_back({info[j].centre, blend_at(info[j].centre), ordinary, is_vowel(s.viseme)});
  }
  keys.push_back({clip.duration, rest, clip_end});
  std::stable_sort(keys.begin(), keys.end(), [](const PendingKey& a, const PendingKey& b) { return a.time < b.time; });
  // Merge keys closer than one frame.
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t k = 0; k + 1 < keys.size(); ++k) {
      PendingKey &a = keys[k], &b = keys[k + 1];
      if (b.time - a.time >= frame - 1e-9) continue;
      if (a.rank != b.rank) {
        keys.erase(keys.begin() + long(a.rank > b.rank ? k + 1 : k));
      } else {
        // Two closures keep the earlier time: the lips must be shut when the sound starts.
        const double time = a.rank == closure ? a.time : 0.5 * (a.time + b.time);
        PendingKey m{time, ParameterValues(n), a.rank, a.vowel || b.vowel};
        for (size_t p = 0; p < n; ++p) m.values[p] = 0.5 * (a.values[p] + b.values[p]);
        keys[k] = std::move(m);
        keys.erase(keys.begin() + long(k) + 1);
      }
      merged = true;
      break;
    }
  }
  // The jaw dips between vowels: a consonant's key opens it no wider than the vowel keys on
  // either side, so each vowel is where the jaw peaks.
  if (jaw_ >= 0)
    for (size_t k = 0; k < keys.size(); ++k) {
      if (keys[k].vowel || keys[k].rank != ordinary) continue;
      double cap = INFINITY;
      for (size_t i = k; i-- > 0 && keys[i].rank != pause && keys[i].rank != clip_end;)
        if (keys[i].vowel) {
          cap = std::min(cap, keys[i].values[size_t(jaw_)]);
          break;
        }
      for (size_t i = k + 1; i < keys.size() && keys[i].rank != pause && keys[i].rank != clip_end; ++i)
        if (keys[i].vowel) {
          cap = std::min(cap, keys[i].values[size_t(jaw_)]);
          break;
        }
      if (std::isfinite(cap)) keys[k].values[size_t(jaw_)] = std::min(keys[k].values[size_t(jaw_)], cap);
    }
  for (size_t i = 0; i < layered_.size(); ++i) {
    MouthTrack track;
    track.parameter = layered_[i];
    track.mode = modes_[i];
    for (const PendingKey& k : keys) track.keys.push_back({clip.start_frame + k.time * fps, k.values[layered_[i]]});
    out.tracks.push_back(std::move(track));
  }
  return out;
}

// ---- the layer ----------------------------------------------------------------------------------

SpeechLayer::SpeechLayer(std::vector<ClipMouth> clips, double fps, const FaceModel& model)
    : clips_(std::move(clips)), fade_frames_(kSpeechFadeSeconds * fps) {
  std::sort(clips_.begin(), clips_.end(),
            [](const ClipMouth& a, const ClipMouth& b) { return a.start_frame < b.start_frame; });
  for (const Parameter& p : model.parameters) {
    min_.push_back(p.min);
    max_.push_back(p.max);
    rest_.push_back(p.default_value);
  }
  for (const ClipMouth& clip : clips_) {
    CompiledClip c{clip.start_frame, clip.end_frame, {}, {}};
    if (!clip.tracks.empty())
      for (const Key& k : clip.tracks.front().keys) c.frames.push_back(k.frame);
    for (const MouthTrack& t : clip.tracks) {
      if (t.keys.size() != c.frames.size() || t.parameter >= model.parameters.size()) continue;
      c.tracks.push_back({t.parameter, t.mode, t.keys, pchip_slopes(t.keys)});
    }
    compiled_.push_back(std::move(c));
  }
}

void SpeechLayer::apply(double frame, std::span<double> parameters) const {
  for (const CompiledClip& clip : compiled_) {
    if (frame < clip.start_frame - fade_frames_) return;  // clips are in time order
    if (frame > clip.end_frame + fade_frames_) continue;
    if (clip.frames.empty()) return;
    double weight = 1.0;
    if (fade_frames_ > 0 && frame < clip.start_frame)
      weight = smoothstep(1.0 - (clip.start_frame - frame) / fade_frames_);
    else if (fade_frames_ > 0 && frame > clip.end_frame)
      weight = smoothstep(1.0 - (frame - clip.end_frame) / fade_frames_);
    // The segment [k, k+1] holding `frame`; before the first key or after the last, that key.
    const auto after = std::upper_bound(clip.frames.begin(), clip.frames.end(), frame);
    const size_t k = size_t(after - clip.frames.begin());
    const bool before = k == 0, beyond = k >= clip.frames.size();
    for (const CompiledTrack& track : clip.tracks) {
      if (track.parameter >= parameters.size()) continue;
      double speech;
      if (before || clip.frames.size() == 1)
        speech = track.keys.front().value;
      else if (beyond)
        speech = track.keys.back().value;
      else
        speech = hermite_at(track.keys[k - 1], track.keys[k], track.slopes[k - 1], track.slopes[k], frame);
      double& value = parameters[track.parameter];
      if (track.mode == LayerMode::add_offset)
        value += weight * (speech - rest_[track.parameter]);
      else
        value += weight * (speech - value);
      value = std::clamp(value, min_[track.parameter], max_[track.parameter]);
    }
    return;
  }
}

}  // namespace mien
