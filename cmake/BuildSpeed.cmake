# What makes a build of Mien quick on a 2-core machine (docs/development.md has the measurements):
#
# - ccache, when installed (script/bootstrap installs it): a build that compiles what an earlier
#   one did, in this clone or another on the machine (its paths are taken relative to the
#   source folder), reads the objects from the cache.
# - Precompiled headers for the heavy header-only libraries every file of a target includes:
#   CLI11 (11 s a file on its own), nlohmann/json, GoogleTest, cpp-httplib.
# - Line tables instead of full debug information: enough for backtraces, profiles and the
#   sanitizers' reports, at a fraction of the compile and link time.

option(MIEN_CCACHE "Compile through ccache when it is installed" ON)
if(MIEN_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(MIEN_CCACHE_PROGRAM ccache)
  if(MIEN_CCACHE_PROGRAM)
    # The sloppiness lets precompiled headers be cached; base_dir and nohashdir let another
    # clone's build (another folder) hit the same entries.
    set(MIEN_CCACHE_LAUNCHER
        ${CMAKE_COMMAND} -E env
        CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
        CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} CCACHE_NOHASHDIR=1
        ${MIEN_CCACHE_PROGRAM})
    set(CMAKE_C_COMPILER_LAUNCHER ${MIEN_CCACHE_LAUNCHER})
    set(CMAKE_CXX_COMPILER_LAUNCHER ${MIEN_CCACHE_LAUNCHER})
  endif()
endif()

# -g1 is GCC's line tables (clang: -gline-tables-only), for every build type that has -g.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(MIEN_LINE_TABLES -g1)
else()
  set(MIEN_LINE_TABLES -gline-tables-only)
endif()
foreach(lang C CXX)
  foreach(config DEBUG RELWITHDEBINFO)
    string(REPLACE "-g" "${MIEN_LINE_TABLES}" CMAKE_${lang}_FLAGS_${config} "${CMAKE_${lang}_FLAGS_${config}}")
  endforeach()
endforeach()

option(MIEN_PCH "Precompile the heavy headers" ON)
# mien_precompile(TARGET HEADER...): TARGET's files are compiled with HEADERs already parsed.
function(mien_precompile target)
  if(MIEN_PCH)
    target_precompile_headers(${target} PRIVATE ${ARGN})
  endif()
endfunction()

# The headers nearly every file of Mien reads through its own headers.
set(MIEN_COMMON_HEADERS
    <algorithm> <array> <cmath> <cstdint> <filesystem> <functional> <map> <memory> <optional> <span>
    <string> <string_view> <variant> <vector> <nlohmann/json.hpp> <glm/glm.hpp>)

# mien_use_late_library(TARGET IMPORTED...): TARGET calls these libraries through tables that
# are filled when first used (core/src/base/shared_library.hpp). It compiles with their headers
# and does not link them.
function(mien_use_late_library target)
  foreach(library ${ARGN})
    target_include_directories(${target} SYSTEM PRIVATE $<TARGET_PROPERTY:${library},INTERFACE_INCLUDE_DIRECTORIES>)
    target_compile_options(${target} PRIVATE $<TARGET_PROPERTY:${library},INTERFACE_COMPILE_OPTIONS>)
  endforeach()
  target_link_libraries(${target} PRIVATE ${CMAKE_DL_LIBS})
endfunction()

# mien_unity(TARGET BATCH): TARGET's files compiled BATCH at a time, as one translation unit
# each (a unity build): the headers every file reads, and the templates every file
# instantiates (nlohmann/json's above all), are compiled once a batch instead of once a file.
option(MIEN_UNITY "Compile the large targets' files in batches (unity builds)" ON)
function(mien_unity target batch)
  if(MIEN_UNITY)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE BATCH UNITY_BUILD_BATCH_SIZE ${batch})
  endif()
endfunction()
