# Fuzz harnesses for every parser of outside input (docs/architecture.md: every loader gets one). In the
# ordinary builds each is linked with replay_main.cpp and replays its committed corpus
# (corpus/<harness>/) as a test; with MIEN_FUZZ (script/fuzz, clang) each is a libFuzzer
# program under ASan and UBSan.
set(MIEN_FUZZ_HARNESSES animation_json session_json gltf_model texture_image query_string http_request speech_text
  audio_file timing_file avatar_file live_link_csv live_message live_audio text_marks)

add_library(mien_fuzz_support STATIC fuzz_support.cpp)
target_include_directories(mien_fuzz_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mien_fuzz_support PUBLIC mien_server PkgConfig::HTTPLIB)
mien_precompile(mien_fuzz_support ${MIEN_COMMON_HEADERS})

# Every replay, for script/test's sanitizer build to build by one name.
if(NOT MIEN_FUZZ)
  add_custom_target(mien_fuzz_replays)
  # The main() of every replay program, compiled once.
  add_library(mien_fuzz_replay_main OBJECT replay_main.cpp)
  target_link_libraries(mien_fuzz_replay_main PRIVATE mien_fuzz_support)
endif()
foreach(harness ${MIEN_FUZZ_HARNESSES})
  if(MIEN_FUZZ)
    add_executable(mien_fuzz_${harness} fuzz_${harness}.cpp)
    target_link_options(mien_fuzz_${harness} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(mien_fuzz_${harness} PRIVATE mien_fuzz_support)
  else()
    add_executable(mien_fuzz_${harness}_replay fuzz_${harness}.cpp)
    target_link_libraries(mien_fuzz_${harness}_replay PRIVATE mien_fuzz_support mien_fuzz_replay_main)
    if(MIEN_PCH)
      target_precompile_headers(mien_fuzz_${harness}_replay REUSE_FROM mien_fuzz_support)
    endif()
    add_dependencies(mien_fuzz_replays mien_fuzz_${harness}_replay)
    add_test(NAME fuzz_corpus_${harness}
      COMMAND mien_fuzz_${harness}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${harness})
    set_tests_properties(fuzz_corpus_${harness} PROPERTIES LABELS fuzz TIMEOUT 600)
    if(harness STREQUAL "speech_text")
      # libespeak-ng crashes on some of its corpus: it runs in `mien speech-worker`, as it does
      # for `mien serve` (mien/speech/speech.hpp).
      add_dependencies(mien_fuzz_${harness}_replay mien)
      set_tests_properties(fuzz_corpus_${harness} PROPERTIES ENVIRONMENT "MIEN_SPEECH_WORKER=$<TARGET_FILE:mien>")
    endif()
  endif()
endforeach()
