# Fuzz harnesses for every parser of outside input (docs/architecture.md: every loader gets one). In the
# ordinary builds they are linked together with replay_main.cpp into mien_fuzz_replay, which
# replays each one's committed corpus (corpus/<harness>/) as a test; with MIEN_FUZZ (script/fuzz,
# clang) each is a libFuzzer program of its own under ASan and UBSan.
set(MIEN_FUZZ_HARNESSES animation_json session_json gltf_model texture_image query_string http_request speech_text
  audio_file timing_file avatar_file live_link_csv live_message live_audio text_marks)

add_library(mien_fuzz_support STATIC fuzz_support.cpp)
target_include_directories(mien_fuzz_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mien_fuzz_support PUBLIC mien_server PkgConfig::HTTPLIB)
mien_precompile(mien_fuzz_support ${MIEN_COMMON_HEADERS})

if(MIEN_FUZZ)
  foreach(harness ${MIEN_FUZZ_HARNESSES})
    add_executable(mien_fuzz_${harness} fuzz_${harness}.cpp)
    target_link_options(mien_fuzz_${harness} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(mien_fuzz_${harness} PRIVATE mien_fuzz_support)
  endforeach()
  return()
endif()

# Outside libFuzzer every harness goes into one program, mien_fuzz_replay HARNESS CORPUS...: a
# program each linked the whole server fourteen times over (1.8 GB under the sanitizers, and a
# CI run out of disk). Each harness's entry points are renamed so that they can sit side by side;
# replay_main.cpp finds them by name in the table written here.
set(replay_table "${CMAKE_CURRENT_BINARY_DIR}/fuzz_harness_table.inc")
set(table_text "// Written by tests/fuzz/CMakeLists.txt: the harnesses mien_fuzz_replay can run.\n")
set(table_rows "")
foreach(harness ${MIEN_FUZZ_HARNESSES})
  add_library(mien_fuzz_harness_${harness} OBJECT fuzz_${harness}.cpp)
  target_link_libraries(mien_fuzz_harness_${harness} PRIVATE mien_fuzz_support)
  target_compile_definitions(mien_fuzz_harness_${harness} PRIVATE LLVMFuzzerTestOneInput=mien_fuzz_test_${harness}
    LLVMFuzzerInitialize=mien_fuzz_initialize_${harness})
  if(MIEN_PCH)
    target_precompile_headers(mien_fuzz_harness_${harness} REUSE_FROM mien_fuzz_support)
  endif()
  string(APPEND table_text "extern \"C\" int mien_fuzz_test_${harness}(const uint8_t*, size_t);\n"
    "extern \"C\" int mien_fuzz_initialize_${harness}(int*, char***) __attribute__((weak));\n")
  string(APPEND table_rows "    {\"${harness}\", mien_fuzz_test_${harness}, mien_fuzz_initialize_${harness}},\n")
endforeach()
string(APPEND table_text "constexpr Harness kHarnesses[] = {\n${table_rows}};\n")
file(CONFIGURE OUTPUT "${replay_table}" CONTENT "${table_text}" @ONLY)

add_executable(mien_fuzz_replay replay_main.cpp)
target_include_directories(mien_fuzz_replay PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(mien_fuzz_replay PRIVATE mien_fuzz_support)
foreach(harness ${MIEN_FUZZ_HARNESSES})
  target_link_libraries(mien_fuzz_replay PRIVATE mien_fuzz_harness_${harness})
  add_test(NAME fuzz_corpus_${harness}
    COMMAND mien_fuzz_replay ${harness} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${harness})
  set_tests_properties(fuzz_corpus_${harness} PROPERTIES LABELS fuzz TIMEOUT 600)
endforeach()
# libespeak-ng crashes on some of speech_text's corpus: it runs in `mien speech-worker`, as it
# does for `mien serve` (mien/speech/speech.hpp).
add_dependencies(mien_fuzz_replay mien)
set_tests_properties(fuzz_corpus_speech_text PROPERTIES ENVIRONMENT "MIEN_SPEECH_WORKER=$<TARGET_FILE:mien>")
# For script/test's sanitizer build to build by one name.
add_custom_target(mien_fuzz_replays DEPENDS mien_fuzz_replay)
