// The /api/v1 service: what its routes share (ApiContext) and the list of its routes. Each
// resource's routes live in http/routes/<resource>.cpp; handlers are plain functions of
// Request → Response over the context.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "http/route_table.hpp"
#include "mien/media/image.hpp"
#include "mien/model/expressions.hpp"
#include "mien/model/face_model.hpp"
#include "mien/render/render.hpp"
#include "models/model_library.hpp"
#include "sessions/export_jobs.hpp"
#include "sessions/session_service.hpp"

namespace mien::http {

struct ApiContext {
  std::shared_ptr<const FaceModel> model;  // the built-in head, whose parameters every model has
  const ExpressionLibrary* expressions = nullptr;
  sessions::SessionService* sessions = nullptr;
  models::ModelLibrary* models = nullptr;  // the built-in head and uploaded avatars
  sessions::JobQueue* jobs = nullptr;
  // Renders a frame for an export, waiting for a free render worker rather than being turned away.
  sessions::RenderFrame render_frame;
  std::string api_key;  // empty: anyone may create sessions
  std::string replica;  // this server's name among the replicas sharing its database
  // Renders and encodes a frame on one of the server's render workers; Error{ErrorCode::busy}
  // when they are all busy and the queue is full.
  std::function<Result<std::vector<uint8_t>>(std::shared_ptr<const FaceModel>, const ParameterValues&, const Scene&,
                                             int, int, ImageFormat)>
      render;
  nlohmann::json openapi;                // this API's own document, served at /api/v1/openapi.json
  std::function<std::string()> metrics;  // Prometheus text
};

// Every route of the API, in the order the document lists them. The handlers keep a reference
// to `context`, which must outlive them.
RouteList api_routes(ApiContext& context);
// The API's component schemas (request and response bodies), with the model's parameters and
// every bound named.
nlohmann::json api_schemas(const FaceModel& model);

}  // namespace mien::http
