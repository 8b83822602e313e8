// The JSON Schemas (2020-12, as OpenAPI 3.1 uses them) of every request and response body.
// Bounds come from the same named constants the readers check, and parameter names and
// ranges from the model, so a client generated from the document knows both. What they are
// built from is in schema_parts.hpp; the models' are in schemas_models.cpp.
#include "http/api.hpp"
#include "http/schema_parts.hpp"
#include "mien/animation/animation.hpp"
#include "mien/io/arkit.hpp"
#include "mien/io/gltf_export.hpp"
#include "mien/media/audio.hpp"
#include "mien/media/webm_writer.hpp"
#include "mien/model/scene.hpp"
#include "mien/render/render.hpp"
#include "mien/speech/speech.hpp"
#include "mien/speech/timing_import.hpp"
#include "sessions/export_jobs.hpp"
#include "sessions/session.hpp"

namespace mien::http {

using namespace schemas;

json api_schemas(const FaceModel& model) {
  json s = json::object();
  s["Problem"] = object(
      {{"type", {{"type", "string"}}},
       {"title", {{"type", "string"}}},
       {"status", integer(400, 599)},
       {"detail", {{"type", "string"}}},
       {"errors",
        {{"type", "array"},
         {"description", "One entry per bad field: an RFC 6901 pointer into the body (or /name for a query parameter)"},
         {"items",
          object({{"pointer", {{"type", "string"}}}, {"message", {{"type", "string"}}}}, {"pointer", "message"})}}}},
      {"type", "title", "status", "detail"}, "RFC 9457 problem details");
  s["Health"] =
      object({{"status", {{"const", "ok"}}},
              {"sessions", whole()},
              {"replica",
               {{"type", "string"},
                {"description", "This server's name among the replicas that share its database (--replica)"}}},
              {"version", {{"type", "string"}}}},
             {"status", "sessions", "replica", "version"});
  add_model_schemas(s, model);
  s["ExpressionPresets"] = object({{"expressions",
                                    {{"type", "array"},
                                     {"items", object({{"name", {{"type", "string"}}},
                                                       {"description", {{"type", "string"}}},
                                                       {"parameters", parameters(model, true)}},
                                                      {"name", "description", "parameters"})}}}},
                                  {"expressions"});
  s["Visemes"] = object({{"visemes", s["ExpressionPresets"]["properties"]["expressions"]}}, {"visemes"});
  s["Voices"] = object({{"voices",
                         {{"type", "array"},
                          {"items", object({{"name", {{"type", "string"}}},
                                            {"language", {{"type", "string"}}},
                                            {"identifier", {{"type", "string"}}},
                                            {"gender", enumeration({"male", "female", "unknown"})}},
                                           {"name", "language", "identifier", "gender"})}}}},
                       {"voices"});
  json speech_request =
      object({{"text", {{"type", "string"}, {"minLength", 1}, {"maxLength", kMaxSpeechTextBytes}}},
              {"voice",
               {{"type", "string"},
                {"maxLength", kMaxVoiceNameLength},
                {"description", "A language (en-us), voice name or identifier; default en-us"}}},
              {"rate", number(kMinSpeechRate, kMaxSpeechRate)},
              {"pitch", number(kMinSpeechPitch, kMaxSpeechPitch)},
              {"ssml", {{"type", "boolean"}, {"description", "The text is SSML (espeak-ng's own support)"}}},
              {"marks",
               {{"type", "boolean"},
                {"description",
                 "Read [happy], [sad 0.5], emoji and <mien:expression name intensity> as expressions "
                 "and leave them unspoken (default true); false speaks the text as written"}}},
              {"start", number(0, kMaxFrame)},
              {"behaviour", behaviour_settings(false)}},
             {"text"},
             "rate in words per minute; start: the frame the speech begins at; behaviour: the speaker's "
             "face (on by default)");
  speech_request["examples"] = json::array({{{"text", "Hello, how are you?"}, {"voice", "en-us"}}});
  s["SpeechRequest"] = speech_request;
  s["SpeechForm"] = object(
      {{"audio",
        {{"type", "string"},
         {"contentMediaType", "audio/*"},
         {"description", "The recording: WAV, FLAC, Ogg (Vorbis, Opus), MP3 or any format libsndfile reads; at most " +
                             std::to_string(kMaxRecordingBytes >> 20) + " MiB and " +
                             format_number(kMaxRecordingSeconds) + " s, " + std::to_string(kMinAudioChannels) + "–" +
                             std::to_string(kMaxAudioChannels) + " channels (mixed down), " +
                             std::to_string(kMinAudioSampleRate) + "–" + std::to_string(kMaxAudioSampleRate) + " Hz"}}},
       {"transcript",
        {{"type", "string"},
         {"maxLength", kMaxSpeechTextBytes},
         {"description", "What the recording says, in the voice's language: the phones are aligned to it"}}},
       {"voice",
        {{"type", "string"},
         {"maxLength", kMaxVoiceNameLength},
         {"description", "The transcript's (or a word timing file's) espeak-ng voice; default en-us"}}},
       {"start", {{"type", "string"}, {"description", "The frame the clip begins at (default: after the last clip)"}}},
       {"cues",
        {{"type", "string"},
         {"maxLength", kMaxTimingFileBytes},
         {"description",
          "A timing file instead of recognition: Rhubarb TSV or JSON, Azure visemes, Oculus visemes, "
          "ARPAbet or IPA phonemes, words or ElevenLabs characters (docs/speech.md)"}}}},
      {}, "audio, or cues (with audio optionally): the job recognises, aligns or imports, then adds the clip");
  s["StatelessSpeechRequest"] = speech_request;
  s["StatelessSpeechRequest"]["properties"]["fps"] = number(kMinFps, kMaxFps);
  json answered_phoneme = timed_phoneme();
  answered_phoneme["properties"]["visemes"] = {{"type", "array"}, {"items", {{"type", "string"}}}};
  answered_phoneme["required"].push_back("visemes");
  json clip = stored_speech_clip();
  clip["properties"]["phonemes"] = {{"type", "array"}, {"items", answered_phoneme}};
  clip["properties"]["end"] = number(0, kMaxFrame);
  clip["properties"]["visemes"] = {{"type", "array"},
                                   {"items", object({{"viseme", {{"type", "string"}}},
                                                     {"phoneme", {{"type", "string"}}},
                                                     {"start", {{"type", "number"}}},
                                                     {"end", {{"type", "number"}}},
                                                     {"frame", {{"type", "number"}}}},
                                                    {"viseme", "phoneme", "start", "end", "frame"})}};
  clip["properties"]["unknown_symbols"] = {{"type", "array"}, {"items", {{"type", "string"}}}};
  clip["properties"]["behaviour"] = behaviour_settings(true);
  for (const char* r :
       {"end", "visemes", "unknown_symbols", "rate", "pitch", "ssml", "prosody", "behaviour", "marks", "expressions"})
    clip["required"].push_back(r);
  json created_clip = clip;  // as POST …/speech answers: with the marks that chose nothing
  created_clip["properties"]["unknown_marks"] = unknown_marks();
  created_clip["required"].push_back("unknown_marks");
  s["SpeechClip"] = revised(clip);
  s["SpeechClip"]["properties"]["location"] = {{"type", "string"}, {"description", "A speech job's: the clip's URL"}};
  s["SpeechClips"] = revised(object({{"clips", {{"type", "array"}, {"items", clip}}}}, {"clips"}));
  s["SpeechClipIds"] = revised(object({{"clips", {{"type", "array"}, {"items", {{"type", "string"}}}}}}, {"clips"}));
  s["SpeechClipCreated"] = revised(created_clip);
  json result = created_clip;
  result["properties"]["fps"] = number(kMinFps, kMaxFps);
  result["properties"]["keyframes"] = {{"type", "array"}, {"items", keyframe(model)}};
  result["properties"]["animation"] = animation(model, true);
  result["properties"]["behaviour_keyframes"] = {
      {"type", "array"},
      {"items", object({{"frame", number(0, kMaxFrame)},
                        {"parameters", {{"type", "object"}, {"additionalProperties", {{"type", "number"}}}}}},
                       {"frame", "parameters"})},
      {"description",
       "What the speaker's face adds at each frame of the clip and a second after it: offsets of the parameters it "
       "moves (the eyelid's negative as it closes); empty when the behaviour is off"}};
  for (const char* r : {"fps", "keyframes", "animation", "behaviour_keyframes"}) result["required"].push_back(r);
  s["SpeechResult"] = result;
  s["Parameters"] = parameters(model, false);
  s["ScenePatch"] = scene(false);
  s["Animation"] = animation(model, false);
  s["AnimationRevised"] = revised(animation(model, true));
  s["AnimationRevised"]["properties"]["fit"] = object(
      {{"frames", whole()},
       {"fps", number(kMinFps, kMaxFps)},
       {"rms", {{"type", "number"}, {"minimum", 0}}},
       {"worst", {{"type", "number"}, {"minimum", 0}}},
       {"worst_shape", {{"type", "string"}}},
       {"worst_time", {{"type", "number"}, {"minimum", 0}}},
       {"ignored_columns", {{"type", "array"}, {"items", {{"type", "string"}}}}}},
      {"frames", "fps", "rms", "worst"},
      "A Live Link Face take's fit: key frames made, its frame rate, the RMS and the worst difference of the ARKit "
      "weights the key frames give from the take's (0..1), where the worst was, and columns that were not read");
  s["AnimationPatch"] = object({{"fps", number(kMinFps, kMaxFps)},
                                {"interpolation", interpolation_enum()},
                                {"tension", number(0, 1)},
                                {"tracks", animation(model, false)["properties"]["tracks"]},
                                {"idle", idle_settings(false)},
                                {"behaviour", behaviour_settings(false)}});
  s["SpeechClipPatch"] = object({{"behaviour", behaviour_settings(false)}}, {"behaviour"},
                                "Merged member by member: {\"enabled\": false} keeps the amount and the seed");
  s["SessionCreate"] = object(
      {{"model", {{"type", "string"}, {"description", "A model's id (GET /models); default: the built-in head"}}},
       {"parameters", schema_ref("Parameters")},
       {"scene", schema_ref("ScenePatch")},
       {"animation", schema_ref("Animation")}},
      {}, "Where the session starts; each part defaults (built-in head, neutral face, default scene, no keys)");
  s["SessionState"] = session_state(model, false);
  s["SessionCreated"] = session_state(model, true);
  s["ParametersChanged"] = revised(object({{"parameters", parameters(model, true)}}, {"parameters"}));
  s["ParametersAt"] = revised(
      object({{"parameters", parameters(model, true)},
              {"frame", number(0, kMaxFrame)},
              {"light", object({{"position", vec3(-kMaxLightCoordinate, kMaxLightCoordinate)}, {"color", vec3(0, 1)}},
                               {"position", "color"})}},
             {"parameters"}));
  json blend = {{"type", "object"},
                {"minProperties", 1},
                {"additionalProperties", number(0, 1)},
                {"description", "Expression weights (presets or the session's own)"}};
  s["ExpressionChoice"] = {
      {"oneOf", json::array({object({{"name", string(sessions::kMaxExpressionNameLength)}}, {"name"}),
                             object({{"blend", blend}}, {"blend"})})},
      {"examples", json::array({{{"name", "happy"}}, {{"blend", {{"happy", 0.7}, {"surprise", 0.3}}}}})}};
  s["SceneRevised"] = revised(object({{"scene", scene(true)}}, {"scene"}));
  s["KeyFrameInput"] = keyframe_input(model, true);
  s["KeyFrameChange"] = keyframe_input(model, false);
  s["KeyFrames"] = revised(object(
      {{"keyframes", {{"type", "array"}, {"items", keyframe(model)}, {"maxItems", kMaxKeyFrames}}}}, {"keyframes"}));
  const json pair = {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 2}, {"maxItems", 2}};
  const json sampled_light =
      object({{"position", {{"type", "array"}, {"items", vec3(-kMaxLightCoordinate, kMaxLightCoordinate)}}},
              {"color", {{"type", "array"}, {"items", vec3(0, 1)}}}},
             {"position", "color"});
  s["Curves"] = revised(object(
      {{"frames", numbers()},
       {"curves", {{"type", "object"}, {"additionalProperties", numbers()}}},
       {"keys", {{"type", "object"}, {"additionalProperties", {{"type", "array"}, {"items", pair}}}}},
       {"tangents", {{"type", "object"}, {"additionalProperties", numbers()}}},
       {"light", sampled_light}},
      {"frames", "curves", "keys", "tangents"},
      "Per parameter, its value at each sampled frame, its keys as [frame, value], and the slope (value per frame) "
      "its key track leaves each key at (empty for linear, step and bspline, which have no tangents)"));
  s["SessionMesh"] =
      object({{"vertices", whole()}, {"revision", integer(1, 9e15)}, {"positions", numbers()}, {"normals", numbers()}},
             {"vertices", "revision", "positions", "normals"});
  s["SessionExpressionInput"] =
      object({{"parameters", schema_ref("Parameters")}}, {},
             "The expression's parameters (unnamed ones neutral); without them, the current ones");
  s["SessionExpression"] =
      revised(object({{"name", string(sessions::kMaxExpressionNameLength)}, {"parameters", parameters(model, true)}},
                     {"name", "parameters"}));
  s["SessionExpressionNames"] =
      revised(object({{"expressions", {{"type", "array"}, {"items", {{"type", "string"}}}}}}, {"expressions"}));
  s["ExportRequest"] =
      object({{"format", enumeration({"webm", "gif", "png-frames", "glb"})},
              {"width", integer(kMinImageSize, kMaxImageSize)},
              {"height", integer(kMinImageSize, kMaxImageSize)},
              {"mode", mode_enum()},
              {"framing", framing_enum()},
              {"from", number(0, kMaxFrame)},
              {"to", number(0, kMaxFrame)},
              {"fps", number(kMinFps, kMaxFps)},
              {"crf", integer(kMinCrf, kMaxCrf)},
              {"bitrate", integer(kMinVideoBitrate, kMaxVideoBitrate)},
              {"speed", integer(kMinVideoSpeed, kMaxVideoSpeed)},
              {"rest_pose", enumeration({"relaxed", "file"})}},
             {},
             "At most " + std::to_string(sessions::kMaxJobFrames) +
                 " frames; fps (default the animation's) steps through its frames; crf (default " +
                 std::to_string(kDefaultCrf) + "), bitrate (kbit/s, instead of crf) and speed (VP9 realtime, default " +
                 std::to_string(kDefaultVideoSpeed) +
                 ") are for webm. mode and framing (default the session's scene's) say how it is drawn. A glb is not "
                 "rendered: width, height, mode, framing and fps are "
                 "refused, and its range may hold " +
                 std::to_string(kMaxGlbSamples) +
                 " frames; its rest_pose is relaxed (the pose shown: an avatar's raised arms lowered, the model's "
                 "rest_pose) or file (the file's own rest)");
  s["ExportRequest"]["examples"] = json::array({{{"format", "webm"}, {"width", 512}, {"height", 512}},
                                                {{"format", "gif"}, {"width", 256}, {"height", 256}},
                                                {{"format", "glb"}}});
  s["Job"] = object(
      {{"id", {{"type", "string"}}},
       {"kind", enumeration({"export", "speech"})},
       {"session", {{"type", "string"}}},
       {"state", enumeration({"queued", "running", "done", "failed"})},
       {"frames_done", whole()},
       {"frames_total", whole()},
       {"progress", number(0, 1)},
       {"error", {{"type", "string"}}},
       {"problems",
        {{"type", "array"},
         {"items",
          object({{"pointer", {{"type", "string"}}}, {"message", {{"type", "string"}}}}, {"pointer", "message"})},
         {"description", "A failed job's problems, each naming the field (as a 422's)"}}},
       {"result",
        {{"type", "string"}, {"description", "Where the result is, once done: the file, or a speech job's clip"}}},
       {"bytes", whole()}},
      {"id", "kind", "session", "state", "progress"}, "An export has frames_done and frames_total");
  {
    json names = json::array(), pose = json::array();
    for (std::string_view n : kArkitShapes) names.push_back(n);
    for (std::string_view n : kLiveLinkPoseColumns) pose.push_back(n);
    const json unit_weights = {
        {"type", "array"}, {"items", number(0, 1)}, {"minItems", kArkitShapeCount}, {"maxItems", kArkitShapeCount}};
    const json angles = {{"type", "array"},
                         {"items", {{"type", "number"}}},
                         {"minItems", kLiveLinkPoseCount},
                         {"maxItems", kLiveLinkPoseCount}};
    s["ArkitFrames"] = object(
        {{"fps", number(kMinFps, kMaxFps)},
         {"names", {{"type", "array"}, {"items", {{"type", "string"}}}, {"const", names}}},
         {"pose_names", {{"type", "array"}, {"items", {{"type", "string"}}}, {"const", pose}}},
         {"frames",
          {{"type", "array"},
           {"items", object({{"frame", number(0, kMaxFrame)},
                             {"time", {{"type", "number"}, {"minimum", 0}}},
                             {"weights", unit_weights},
                             {"pose", angles}},
                            {"frame", "time", "weights", "pose"})}}}},
        {"fps", "names", "pose_names", "frames"},
        "ARKit's 52 blendshape weights per frame (in `names` order) and the head and eye angles in radians (in "
        "`pose_names` order), from the parameters through the ARKit mapping (docs/interchange.md); time 0 is `from`");
  }
  s["RenderRequest"] =
      object({{"model", {{"type", "string"}, {"description", "A model's id (default: the built-in head)"}}},
              {"parameters", schema_ref("Parameters")},
              {"expression", string(sessions::kMaxExpressionNameLength)},
              {"blend", blend},
              {"animation", schema_ref("Animation")},
              {"frame", number(0, kMaxFrame)},
              {"scene", schema_ref("ScenePatch")},
              {"width", integer(kMinImageSize, kMaxImageSize)},
              {"height", integer(kMinImageSize, kMaxImageSize)},
              {"format", enumeration({"png", "bmp", "jpg", "jpeg", "webp"})}},
             {}, "Everything a frame needs; parameters apply over the expression or blend");
  s["RenderRequest"]["examples"] = json::array({{{"expression", "happy"}, {"width", 256}, {"height", 256}}});
  return s;
}

}  // namespace mien::http
