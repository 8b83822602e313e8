find_package(GTest REQUIRED)
include(GoogleTest)

# Unit tests of libmien_core: one file per module.
add_executable(mien_unit_tests
  unit/test_support.cpp
  unit/test_support_test.cpp
  unit/parameters_test.cpp
  unit/deform_test.cpp
  unit/expressions_test.cpp
  unit/asset_test.cpp
  unit/head_and_neck_test.cpp
  unit/close_up_test.cpp
  unit/proportions_test.cpp
  unit/idle_test.cpp
  unit/behaviour_test.cpp
  unit/feeling_test.cpp
  unit/image_test.cpp
  unit/gif_writer_test.cpp
  unit/render_test.cpp
  unit/interpolation_test.cpp
  unit/animation_test.cpp
  unit/json_reader_test.cpp
  unit/viseme_test.cpp
  unit/lipsync_test.cpp
  unit/webm_writer_test.cpp
  unit/timing_import_test.cpp
  unit/recognizer_test.cpp
  unit/recording_test.cpp
  unit/media_probe.cpp
  unit/gltf_export_test.cpp
  unit/arkit_test.cpp
  unit/avatar_test.cpp
)
target_include_directories(mien_unit_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/bench)  # bench: speech_sentences.hpp
mien_precompile(mien_unit_tests ${MIEN_COMMON_HEADERS} <gtest/gtest.h>)
mien_unity(mien_unit_tests 6)
target_link_libraries(mien_unit_tests PRIVATE mien_core TinyGLTF::TinyGLTF GTest::gtest GTest::gtest_main Threads::Threads)
target_compile_definitions(mien_unit_tests PRIVATE
  MIEN_TEST_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  MIEN_TEST_BUILD_FACE_ASSET="$<TARGET_FILE:build_face_asset>"
  MIEN_TEST_MAKE_AVATAR="$<TARGET_FILE:make_test_avatar>")
add_dependencies(mien_unit_tests build_face_asset make_test_avatar)
gtest_discover_tests(mien_unit_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# The deformation tests again, against the plain loops that CPUs without AVX-512 run (this
# machine's would always take the AVX-512 versions): deform.cpp compiled with
# MIEN_PORTABLE_LOOPS, whose definitions the linker takes instead of libmien_core's.
add_executable(mien_portable_deform_tests
  unit/test_support.cpp
  unit/deform_test.cpp
  ${CMAKE_SOURCE_DIR}/core/src/model/deform.cpp
)
target_include_directories(mien_portable_deform_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/core/src)
target_link_libraries(mien_portable_deform_tests PRIVATE mien_core GTest::gtest GTest::gtest_main Threads::Threads)
target_compile_definitions(mien_portable_deform_tests PRIVATE MIEN_TEST_SOURCE_DIR="${CMAKE_SOURCE_DIR}" MIEN_PORTABLE_LOOPS)
set_source_files_properties(${CMAKE_SOURCE_DIR}/core/src/model/deform.cpp PROPERTIES COMPILE_OPTIONS "$<$<NOT:$<CONFIG:Debug>>:-O3>;-fno-math-errno")
gtest_discover_tests(mien_portable_deform_tests TEST_PREFIX "portable_loops." PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# The server's own rules that need no server running: how an Error becomes a problem answer.
# The table of a library opened on first use (core/src/base/shared_library.hpp), the job queue
# on a database file, and the live channel's clauses and messages.
add_executable(mien_server_unit_tests unit/problem_test.cpp unit/shared_library_test.cpp unit/job_queue_test.cpp
  unit/live_protocol_test.cpp)
target_link_libraries(mien_server_unit_tests PRIVATE mien_server mien_core_internal GTest::gtest GTest::gtest_main ${CMAKE_DL_LIBS})
mien_precompile(mien_server_unit_tests ${MIEN_COMMON_HEADERS} <gtest/gtest.h>)
gtest_discover_tests(mien_server_unit_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

add_executable(mien_allocation_tests unit/allocation_test.cpp unit/test_support.cpp)
target_include_directories(mien_allocation_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mien_allocation_tests PRIVATE mien_core GTest::gtest GTest::gtest_main)
target_compile_definitions(mien_allocation_tests PRIVATE MIEN_TEST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(mien_allocation_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# The `mien` command line, run as a real process.
add_executable(mien_cli_tests cli/cli_test.cpp cli/cli_animation_test.cpp cli/cli_speech_test.cpp cli/cli_video_test.cpp
  unit/test_support.cpp unit/media_probe.cpp)
target_include_directories(mien_cli_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
mien_precompile(mien_cli_tests ${MIEN_COMMON_HEADERS} <gtest/gtest.h>)
target_link_libraries(mien_cli_tests PRIVATE mien_core GTest::gtest GTest::gtest_main)
target_compile_definitions(mien_cli_tests PRIVATE
  MIEN_TEST_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  MIEN_TEST_CLI="$<TARGET_FILE:mien>"
  MIEN_TEST_MAKE_AVATAR="$<TARGET_FILE:make_test_avatar>")
add_dependencies(mien_cli_tests mien make_test_avatar)
gtest_discover_tests(mien_cli_tests PROPERTIES LABELS cli DISCOVERY_TIMEOUT 60)

# The Khronos glTF-Validator (npm gltf-validator, installed by script/bootstrap) on the asset.
find_program(NODE_EXECUTABLE node REQUIRED)
add_test(NAME gltf_validator
  COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/validate-gltf.mjs ${CMAKE_SOURCE_DIR}/core/data/face.gltf)
set_tests_properties(gltf_validator PROPERTIES LABELS tools)
# …and on what `mien export --out FILE.glb` writes: every curve kind, a range, a still face, speech.
add_test(NAME gltf_validator_exports
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/validate_exports.sh $<TARGET_FILE:mien> ${NODE_EXECUTABLE})
set_tests_properties(gltf_validator_exports PROPERTIES LABELS tools)

# The HTTP API: the real `mien serve`, started by the tests on free loopback ports.
add_executable(mien_api_tests
  api/service_api_test.cpp
  api/sessions_api_test.cpp
  api/parameters_api_test.cpp
  api/animation_api_test.cpp
  api/render_api_test.cpp
  api/speech_api_test.cpp api/lipsync_api_test.cpp api/video_api_test.cpp
  api/interchange_api_test.cpp
  api/models_api_test.cpp
  api/idle_api_test.cpp
  api/behaviour_api_test.cpp
  api/feeling_api_test.cpp
  api/storage_api_test.cpp
  api/live_api_test.cpp
  api/live_audio_api_test.cpp
  unit/test_support.cpp
  unit/media_probe.cpp)
# Boost.Beast's client: compiled on its own, out of the batches and the precompiled header.
set_source_files_properties(api/live_api_test.cpp api/live_audio_api_test.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON SKIP_PRECOMPILE_HEADERS ON)
target_include_directories(mien_api_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
mien_precompile(mien_api_tests ${MIEN_COMMON_HEADERS} <gtest/gtest.h> <httplib.h>)
mien_unity(mien_api_tests 6)
target_link_libraries(mien_api_tests PRIVATE mien_core Boost::headers TinyGLTF::TinyGLTF GTest::gtest GTest::gtest_main PkgConfig::HTTPLIB PkgConfig::LIBPQ PkgConfig::OPUS Threads::Threads)
target_compile_definitions(mien_api_tests PRIVATE
  MIEN_TEST_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  MIEN_TEST_CLI="$<TARGET_FILE:mien>"
  MIEN_TEST_MAKE_AVATAR="$<TARGET_FILE:make_test_avatar>")
add_dependencies(mien_api_tests mien make_test_avatar)
# Every response they receive is logged and then checked against the OpenAPI document
# (api/validate_responses.mjs, with ajv): the log is emptied first, checked after them all.
set(MIEN_API_RESPONSE_LOG ${CMAKE_CURRENT_BINARY_DIR}/api-responses)
add_test(NAME api_response_log_reset
  COMMAND sh -c "rm -rf '${MIEN_API_RESPONSE_LOG}' && mkdir -p '${MIEN_API_RESPONSE_LOG}'")
set_tests_properties(api_response_log_reset PROPERTIES LABELS api FIXTURES_SETUP api_response_log)
# Each backend's own tests are left out of the other's run: two replicas need PostgreSQL; the
# SQLite file's backup and hand-written old schema need SQLite.
set(MIEN_SQLITE_ONLY_TESTS "Api.AnOnlineBackupRestoresTheStateItWasTakenAt:Storage.AnOlderDatabaseIsUpgradedAndANewerOneRefused")
gtest_discover_tests(mien_api_tests TEST_FILTER "-Replicas.*" DISCOVERY_TIMEOUT 60 PROPERTIES LABELS api
  ENVIRONMENT "MIEN_API_RESPONSE_LOG=${MIEN_API_RESPONSE_LOG}"
  FIXTURES_REQUIRED api_response_log FIXTURES_SETUP api_responses)
# The same suite on PostgreSQL: a scratch server (script/lib/scratch-postgres, as an unprivileged
# user, in a directory of /tmp) for the run, each test's servers on a database of their own.
set(MIEN_POSTGRES_URL_FILE ${CMAKE_CURRENT_BINARY_DIR}/postgres.url)
add_test(NAME postgres_start COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/postgres_fixture.sh start ${MIEN_POSTGRES_URL_FILE})
set_tests_properties(postgres_start PROPERTIES LABELS postgresql FIXTURES_SETUP postgres)
add_test(NAME postgres_stop COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/postgres_fixture.sh stop ${MIEN_POSTGRES_URL_FILE})
set_tests_properties(postgres_stop PROPERTIES LABELS postgresql FIXTURES_CLEANUP postgres)
# (gtest_discover_tests passes no lists in PROPERTIES: one variable and one fixture each; the
# responses go to their own log beside the URL file, which the postgres fixture empties, so
# that `ctest -L api` and the sanitizer run need none of this.)
gtest_discover_tests(mien_api_tests TEST_PREFIX "postgresql." TEST_FILTER "-${MIEN_SQLITE_ONLY_TESTS}"
  DISCOVERY_TIMEOUT 60 PROPERTIES LABELS postgresql
  ENVIRONMENT "MIEN_TEST_POSTGRES_FILE=${MIEN_POSTGRES_URL_FILE}"
  FIXTURES_REQUIRED postgres FIXTURES_SETUP api_responses_postgresql)
add_test(NAME api_responses_on_postgresql_match_the_openapi_document
  COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/api/validate_responses.mjs ${CMAKE_CURRENT_BINARY_DIR}/api-responses-postgresql)
set_tests_properties(api_responses_on_postgresql_match_the_openapi_document PROPERTIES
  LABELS postgresql
  FIXTURES_REQUIRED "postgres;api_responses_postgresql"
  ENVIRONMENT "MIEN_BIN=$<TARGET_FILE:mien>")
add_test(NAME api_responses_match_the_openapi_document
  COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/api/validate_responses.mjs ${MIEN_API_RESPONSE_LOG})
set_tests_properties(api_responses_match_the_openapi_document PROPERTIES
  LABELS api
  FIXTURES_REQUIRED "api_response_log;api_responses"
  ENVIRONMENT "MIEN_BIN=$<TARGET_FILE:mien>")

# The browser editor end to end: Debian's Chromium driven by playwright-core (tests/package.json)
# against a real `mien serve`; screenshots in test-artifacts/e2e/. Alone, so that a busy machine
# does not slow the browser into its timeouts.
foreach(suite editor view access speech interchange video avatar live)
  add_test(NAME e2e_${suite} COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/e2e/${suite}.test.mjs)
  set_tests_properties(e2e_${suite} PROPERTIES
    LABELS e2e
    RUN_SERIAL TRUE
    TIMEOUT 900
    ENVIRONMENT "MIEN_BIN=$<TARGET_FILE:mien>;MIEN_TEST_MAKE_AVATAR=$<TARGET_FILE:make_test_avatar>;MIEN_E2E_ARTIFACTS=${CMAKE_SOURCE_DIR}/test-artifacts/e2e")
endforeach()

# The Dockerfile's stages as scripts (no Docker engine here): build-stage into a scratch prefix,
# runtime-stage --check, and the installed tree serving on its own.
add_test(NAME deploy_stages COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/stages_test.sh ${CMAKE_BINARY_DIR})
# (It and docs_commands, whose README block runs script/server, both run cmake --build in
# build/: never at the same time.)
set_tests_properties(deploy_stages PROPERTIES LABELS deploy TIMEOUT 600 RESOURCE_LOCK build_directory)

# docker/nginx in front of a real `mien serve`, with Debian's nginx on loopback.
add_test(NAME deploy_nginx COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/nginx_test.sh $<TARGET_FILE:mien>)
set_tests_properties(deploy_nginx PROPERTIES LABELS deploy TIMEOUT 300)
# Three replicas on a scratch PostgreSQL behind nginx, one killed with -9 while 8 clients edit.
add_test(NAME deploy_replicas COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/deploy/replicas.test.mjs)
set_tests_properties(deploy_replicas PROPERTIES LABELS deploy TIMEOUT 300 RUN_SERIAL TRUE
  ENVIRONMENT "MIEN_BIN=$<TARGET_FILE:mien>")
add_test(NAME deploy_kubernetes COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/deploy/k8s_check.mjs)
set_tests_properties(deploy_kubernetes PROPERTIES LABELS deploy ENVIRONMENT "MIEN_BIN=$<TARGET_FILE:mien>")
add_test(NAME deploy_compose COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/deploy/compose_check.mjs)
set_tests_properties(deploy_compose PROPERTIES LABELS deploy)

# Every ```sh block of README.md and docs/*.md, run as written against a real server.
add_test(NAME docs_commands COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/docs/doc_commands.test.mjs)
set_tests_properties(docs_commands PROPERTIES
  LABELS docs
  RESOURCE_LOCK build_directory
  TIMEOUT 600
  ENVIRONMENT "MIEN_BIN=$<TARGET_FILE:mien>")

# The live channel's AsyncAPI document, by @asyncapi/parser, against docs/live.md.
add_test(NAME docs_live_asyncapi COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/docs/live_asyncapi.test.mjs)
set_tests_properties(docs_live_asyncapi PROPERTIES LABELS docs)

# What the suite may call: only programs that script/bootstrap's packages bring (script/test
# runs every test with PATH limited to them).
# Core's layers include only the layers below them (docs/architecture.md).
add_test(NAME core_layers COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/check_layers.mjs ${CMAKE_SOURCE_DIR})
set_tests_properties(core_layers PROPERTIES LABELS tools)

add_test(NAME provided_path COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/provided_path_test.sh)
set_tests_properties(provided_path PROPERTIES LABELS tools)

# A client generated from the OpenAPI document (openapi-typescript) type-checks and runs a
# small example script (api/typed-client/example.ts) against a real server.
add_test(NAME api_typed_client
  COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/api/typed_client.mjs ${CMAKE_CURRENT_BINARY_DIR}/typed-client)
set_tests_properties(api_typed_client PROPERTIES LABELS api ENVIRONMENT "MIEN_BIN=$<TARGET_FILE:mien>")

# The fuzz harnesses' committed corpora, replayed (fuzz/CMakeLists.txt).
add_subdirectory(fuzz)
