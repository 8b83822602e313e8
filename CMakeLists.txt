cmake_minimum_required(VERSION 3.25)
project(mien VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(MIEN_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MIEN_BUILD_TESTS "Build the tests" ON)
option(MIEN_BUILD_BENCH "Build the benchmarks" ON)
# libFuzzer programs of the fuzz harnesses (clang; script/fuzz), and nothing else.
option(MIEN_FUZZ "Build the libFuzzer harnesses (clang) instead of the tests" OFF)

if(MIEN_FUZZ)
  set(MIEN_SANITIZE ON)
  set(MIEN_BUILD_TESTS OFF)
  set(MIEN_BUILD_BENCH OFF)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(MIEN_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# Not -Wmissing-field-initializers (of -Wextra): the code leaves out of an aggregate's braces the
# fields that take their default member initializers, on purpose (LLVM and Chromium turn it off
# for the same reason).
add_compile_options(-Wall -Wextra -Wpedantic -Wno-missing-field-initializers)
include(cmake/BuildSpeed.cmake)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(PkgConfig REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(glm REQUIRED)
find_package(TinyGLTF REQUIRED)
# Debian's OpenImageIO CMake package names /usr/include/opencv4 (from libopencv-dev) as an
# include directory; pkg-config gives the same library without that dependency.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)        # PostgreSQL: several replicas on one database
pkg_check_modules(CRYPTO REQUIRED IMPORTED_TARGET libcrypto)
pkg_check_modules(LIBARCHIVE REQUIRED IMPORTED_TARGET libarchive)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)           # PNG in (textures, frames read back)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate) # PNG out, fast
pkg_check_modules(ESPEAK REQUIRED IMPORTED_TARGET espeak-ng)    # speech: text to phonemes and audio
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)     # WAV out (and audio in)
pkg_check_modules(VPX REQUIRED IMPORTED_TARGET vpx)             # video: VP9
pkg_check_modules(OPUS REQUIRED IMPORTED_TARGET opus)           # video: its sound
pkg_check_modules(SAMPLERATE REQUIRED IMPORTED_TARGET samplerate) # video: the sound at 48 kHz
pkg_check_modules(MATROSKA REQUIRED IMPORTED_TARGET libmatroska libebml)
# Lip sync from recorded audio. Debian's pocketsphinx.pc names /usr/include/sphinxbase, which
# multiarch moved, so the headers are found here and the libraries from pkg-config.
pkg_check_modules(POCKETSPHINX REQUIRED pocketsphinx sphinxbase)
find_path(POCKETSPHINX_INCLUDE_DIR pocketsphinx.h PATH_SUFFIXES pocketsphinx REQUIRED)
find_path(SPHINXBASE_INCLUDE_DIR sphinxbase/fsg_model.h REQUIRED)
add_library(mien_pocketsphinx INTERFACE)
target_include_directories(mien_pocketsphinx SYSTEM INTERFACE
  ${POCKETSPHINX_INCLUDE_DIR} ${SPHINXBASE_INCLUDE_DIR} ${SPHINXBASE_INCLUDE_DIR}/sphinxbase)
target_link_libraries(mien_pocketsphinx INTERFACE ${POCKETSPHINX_LIBRARIES}) # video: the WebM container
# video: RGBA to I420 (Debian ships libyuv without a pkg-config file)
find_path(LIBYUV_INCLUDE_DIR libyuv.h REQUIRED)
find_library(LIBYUV_LIBRARY yuv REQUIRED)
find_package(meshoptimizer CONFIG REQUIRED)  # avatars in: EXT_meshopt_compression
find_package(draco CONFIG REQUIRED)          # avatars in: KHR_draco_mesh_compression
find_package(Boost 1.74 REQUIRED CONFIG)  # Boost.Beast: the live channel's WebSocket (server/live/)
find_package(GIF 5 REQUIRED)  # giflib: animated GIF export (core/src/media/gif_writer.cpp)

# Where the default face asset lives in the source tree; `mien` falls back to it when
# MIEN_DATA_DIR is unset and no installed copy sits next to the binary.
set(MIEN_SOURCE_DATA_DIR ${CMAKE_SOURCE_DIR}/core/data)

add_subdirectory(core)
add_subdirectory(tools)
add_subdirectory(server)
if(MIEN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
elseif(MIEN_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(MIEN_BUILD_BENCH)
  add_subdirectory(bench)
endif()
