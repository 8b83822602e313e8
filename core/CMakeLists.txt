add_library(mien_core
  # base: errors, JSON reading, numbers, files (uses nothing)
  src/base/json_reader.cpp
  src/base/numbers.cpp
  src/base/file_io.cpp
  src/base/text.cpp
  # model: the face, its rig, deformation, expressions, the scene
  src/model/face_model.cpp
  src/model/parameters.cpp
  src/model/deform.cpp
  src/model/deform_plan.cpp
  src/model/expressions.cpp
  src/model/scene.cpp
  src/model/framing.cpp
  src/model/camera_fit.cpp
  src/model/rig_table.cpp
  src/model/rig.cpp
  src/model/geometry.cpp
  # media: pictures and sounds, their codecs, the GIF and WebM writers
  src/media/image.cpp
  src/media/png_codec.cpp
  src/media/oiio_loader.cpp
  src/media/audio.cpp
  src/media/audio_stream.cpp
  src/media/gif_writer.cpp
  src/media/webm_writer.cpp
  # speech: synthesis, phones and visemes, recognition, timing files
  src/speech/speech.cpp
  src/speech/phone_sets.cpp
  src/speech/visemes.cpp
  src/speech/recognizer.cpp
  src/speech/timing_import.cpp
  src/speech/recorded_speech.cpp
  src/speech/prosody.cpp
  src/speech/text_marks.cpp
  # animation: curves, key frames, idle life, lip sync, the export loop, the sound track
  src/animation/interpolation.cpp
  src/animation/animation.cpp
  src/animation/idle.cpp
  src/animation/behaviour.cpp
  src/animation/feeling.cpp
  src/animation/lipsync.cpp
  src/animation/animation_sound.cpp
  src/animation/frame_export.cpp
  # render: GL contexts and the renderer
  src/render/gl_context.cpp
  src/render/render.cpp
  # io: the asset's reader, glTF out, avatars in, ARKit, model JSON
  src/io/gltf_value.cpp
  src/io/gltf_accessors.cpp
  src/io/gltf_face_reader.cpp
  src/io/gltf_builder.cpp
  src/io/gltf_export.cpp
  src/io/gltf_compression.cpp
  src/io/gltf_resources.cpp
  src/io/avatar.cpp
  src/io/avatar_rig.cpp
  src/io/arm_pose.cpp
  src/io/arkit.cpp
  src/io/model_json.cpp
)
add_library(mien::core ALIAS mien_core)
mien_precompile(mien_core ${MIEN_COMMON_HEADERS})
mien_unity(mien_core 8)
target_include_directories(mien_core
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${LIBYUV_INCLUDE_DIR})
target_compile_definitions(mien_core PRIVATE MIEN_SOURCE_DATA_DIR="${MIEN_SOURCE_DATA_DIR}")
target_link_libraries(mien_core
  PUBLIC glm::glm nlohmann_json::nlohmann_json
  PRIVATE TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer draco::draco PkgConfig::VPX PkgConfig::OPUS PkgConfig::SAMPLERATE PkgConfig::MATROSKA ${LIBYUV_LIBRARY} PkgConfig::PNG PkgConfig::LIBDEFLATE GIF::GIF
          Threads::Threads ${CMAKE_DL_LIBS})

# The formats that need OpenImageIO, as a plugin loaded on first use (src/media/oiio_codecs.hpp):
# lib/mien/ beside bin/, in the build tree as when installed.
# libOSMesa, libEGL, libespeak-ng, libsndfile and PocketSphinx (and libpq and libarchive,
# server/CMakeLists.txt) are opened when first used, not linked (src/base/shared_library.hpp):
# their headers only. Sanitizer builds too: linked, OpenImageIO's 260 libraries made every
# sanitized process take half a second to start.
mien_use_late_library(mien_core PkgConfig::OSMESA PkgConfig::EGL PkgConfig::ESPEAK PkgConfig::SNDFILE mien_pocketsphinx)

add_library(mien_oiio MODULE src/media/oiio_plugin.cpp)
target_include_directories(mien_oiio PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(mien_oiio PRIVATE PkgConfig::OIIO glm::glm)
set_target_properties(mien_oiio PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/mien)
add_dependencies(mien_core mien_oiio)
install(TARGETS mien_oiio LIBRARY DESTINATION lib/mien COMPONENT runtime)

# Internal headers (src/) for the asset tool, which shares the glTF helpers.
add_library(mien_core_internal INTERFACE)
target_include_directories(mien_core_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# PocketSphinx's headers define int64 and uint64, as other libraries' do: compiled alone.
set_source_files_properties(src/speech/recognizer.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
# The deformation inner loops gain ~12% from -O3's vectoriser (docs/performance.md); Debug
# builds stay unoptimised. Without the precompiled header too: clang (script/fuzz) refuses one
# made without -fno-math-errno.
set_source_files_properties(src/model/deform.cpp PROPERTIES COMPILE_OPTIONS "$<$<NOT:$<CONFIG:Debug>>:-O3>;-fno-math-errno"
  SKIP_UNITY_BUILD_INCLUSION ON SKIP_PRECOMPILE_HEADERS ON)
