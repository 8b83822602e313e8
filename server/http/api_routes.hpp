// The /api/v1 routes: handlers are plain functions of Request → Response over an ApiContext.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "http/http_types.hpp"
#include "mien/expressions.hpp"
#include "mien/face_model.hpp"
#include "mien/image.hpp"
#include "mien/render.hpp"
#include "sessions/export_jobs.hpp"
#include "sessions/session_service.hpp"

namespace mien::http {

struct ApiContext {
  std::shared_ptr<const FaceModel> model;
  const ExpressionLibrary* expressions = nullptr;
  sessions::SessionService* sessions = nullptr;
  sessions::ExportJobs* jobs = nullptr;
  std::string api_key;  // empty: anyone may create sessions
  // Renders a frame on one of the server's render workers; Error{ErrorCode::busy} when they
  // are all busy and the queue is full.
  std::function<Result<Image>(const ParameterValues&, const Scene&, int, int)> render;
  nlohmann::json openapi;
  std::function<std::string()> metrics;  // Prometheus text
};

struct RouteInfo {
  std::string method, path, summary;
};

std::vector<RouteInfo> add_api_routes(Router& router, ApiContext& context);
nlohmann::json openapi_document(const std::vector<RouteInfo>& routes);

}  // namespace mien::http
