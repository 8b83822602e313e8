#include "http/api.hpp"

#include "http/routes/routes.hpp"

namespace mien::http {

RouteList api_routes(ApiContext& context) {
  RouteList routes;
  routes::add_service_routes(routes, context);
  routes::add_model_routes(routes, context);
  routes::add_session_routes(routes, context);
  routes::add_parameter_routes(routes, context);
  routes::add_animation_routes(routes, context);
  routes::add_expression_routes(routes, context);
  routes::add_speech_routes(routes, context);
  routes::add_live_routes(routes, context);
  routes::add_mesh_routes(routes, context);
  routes::add_render_routes(routes, context);
  routes::add_job_routes(routes, context);
  routes::add_interchange_routes(routes, context);
  return routes;
}

}  // namespace mien::http
