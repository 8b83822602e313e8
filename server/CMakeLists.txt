# The `mien` executable. Its server parts live in a library so the API tests can link them.
add_library(mien_server STATIC
  http/http_types.cpp
  http/problem.cpp
  http/http_server.cpp
  http/connection_threads.cpp
  http/connection_stream.cpp
  http/api.cpp
  http/route_table.cpp
  http/schemas.cpp
  http/schemas_models.cpp
  http/schema_parts.cpp
  http/routes/support.cpp
  http/routes/service.cpp
  http/routes/models.cpp
  http/routes/sessions.cpp
  http/routes/parameters.cpp
  http/routes/animation.cpp
  http/routes/expressions.cpp
  http/routes/mesh.cpp
  http/routes/render.cpp
  http/routes/jobs.cpp
  http/routes/speech.cpp
  http/routes/speech_form.cpp
  http/routes/interchange.cpp
  http/routes/live.cpp
  http/metrics.cpp
  sessions/session.cpp
  storage/database.cpp
  storage/sqlite_database.cpp
  storage/postgres_database.cpp
  storage/migrations.cpp
  storage/store.cpp
  sessions/session_service.cpp
  sessions/export_jobs.cpp
  sessions/job_queue.cpp
  render/render_pool.cpp
  models/model_library.cpp
  security/secrets.cpp
  live/audio_listener.cpp
  live/clause_splitter.cpp
  live/live_protocol.cpp
  live/live_service.cpp
  live/live_stream.cpp
  live/recorder.cpp
)
target_include_directories(mien_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
mien_precompile(mien_server ${MIEN_COMMON_HEADERS})
mien_unity(mien_server 8)
# Boost.Beast and Asio take half a minute to compile: in a file of their own, out of the batches
# (and of the precompiled header), so that a change elsewhere does not recompile them.
set_source_files_properties(live/live_stream.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON SKIP_PRECOMPILE_HEADERS ON)
mien_use_late_library(mien_server PkgConfig::LIBPQ PkgConfig::LIBARCHIVE)
target_include_directories(mien_server PRIVATE ${CMAKE_SOURCE_DIR}/core/src)  # base/shared_library.hpp
target_link_libraries(mien_server PUBLIC mien_core Boost::headers PkgConfig::HTTPLIB PkgConfig::SQLITE3 PkgConfig::CRYPTO Threads::Threads
  PRIVATE PkgConfig::OPUS)  # (live audio in: an Opus packet's length)

add_executable(mien
  main.cpp
  cli/cli_common.cpp
  cli/info_command.cpp
  cli/render_command.cpp
  cli/frame_options.cpp
  cli/animation_support.cpp
  cli/sample_command.cpp
  cli/export_command.cpp
  cli/plot_command.cpp
  cli/import_command.cpp
  cli/speak_command.cpp
  cli/serve_command.cpp
  cli/backup_command.cpp
  cli/migrate_command.cpp
)
target_include_directories(mien PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
mien_precompile(mien ${MIEN_COMMON_HEADERS} <CLI/CLI.hpp>)
mien_unity(mien 8)
target_link_libraries(mien PRIVATE mien_server CLI11::CLI11)

# `cmake --install build --component runtime`: the binary, the head asset and the editor
# (with the npm modules it loads at run time, without their sources and docs).
install(TARGETS mien RUNTIME DESTINATION bin COMPONENT runtime)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/core/data/ DESTINATION share/mien COMPONENT runtime)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/web/ DESTINATION share/mien/web COMPONENT runtime
  PATTERN "README.md" EXCLUDE
  PATTERN "package.json" EXCLUDE
  PATTERN "package-lock.json" EXCLUDE
  PATTERN "node_modules/three/src" EXCLUDE
  PATTERN "node_modules/three/examples/fonts" EXCLUDE
  PATTERN "node_modules/three/examples/jsm/libs" EXCLUDE
  PATTERN "node_modules/.package-lock.json" EXCLUDE)
