// Each resource's routes, added to the API's list (http/api.cpp puts them in order).
#pragma once

#include "http/api.hpp"
#include "mien/animation/animation.hpp"
#include "mien/media/audio.hpp"

namespace mien::http::routes {

void add_service_routes(RouteList& routes, ApiContext& context);      // health, openapi.json, metrics
void add_model_routes(RouteList& routes, ApiContext& context);        // the model, its mesh and textures, presets
void add_session_routes(RouteList& routes, ApiContext& context);      // create, read, delete, undo, redo, events
void add_parameter_routes(RouteList& routes, ApiContext& context);    // parameters, expressions applied, scene
void add_animation_routes(RouteList& routes, ApiContext& context);    // key frames, the animation file, curves
void add_expression_routes(RouteList& routes, ApiContext& context);   // the session's own expressions
void add_mesh_routes(RouteList& routes, ApiContext& context);         // deformed meshes and clips
void add_render_routes(RouteList& routes, ApiContext& context);       // frames, stateless renders
void add_job_routes(RouteList& routes, ApiContext& context);          // export jobs
void add_speech_routes(RouteList& routes, ApiContext& context);       // voices, visemes, speech clips, audio
void add_interchange_routes(RouteList& routes, ApiContext& context);  // glTF out
void add_live_routes(RouteList& routes, ApiContext& context);         // the live channel (a WebSocket)

// Shared between route modules (http/routes/speech.cpp): a session animation's sound through the
// server's synthesis cache and the session's recordings, for audio.wav and video exports, and
// an Error (for problem()) when it fails.
Result<SoundTrack> cached_animation_sound(ApiContext& context, const std::string& session_id,
                                          const Animation& animation);

// (http/routes/jobs.cpp) A job as the API shows it, and the 202 that starts one.
nlohmann::json job_json(const sessions::JobStatus& job);
Response job_accepted(ApiContext& context, const Result<std::string>& job_id);  // 503 if it was not queued

}  // namespace mien::http::routes
