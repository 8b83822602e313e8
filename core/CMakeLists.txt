add_library(mien_core
  src/model/face_model.cpp
  src/model/parameters.cpp
  src/model/deform.cpp
  src/model/deform_plan.cpp
  src/model/expressions.cpp
  src/model/scene.cpp
  src/model/rig_table.cpp
  src/animation/interpolation.cpp
  src/animation/animation.cpp
  src/animation/idle.cpp
  src/render/gl_context.cpp
  src/render/renderer.cpp
  src/io/image_io.cpp
  src/io/gif_writer.cpp
  src/io/gltf_value.cpp
  src/io/model_json.cpp
  src/io/json_reader.cpp
  src/io/file_io.cpp
  src/io/gltf_accessors.cpp
  src/io/gltf_face_reader.cpp
  src/io/glb_writer.cpp
  src/io/arkit_mapping.cpp
  src/io/avatar_reader.cpp
  src/io/gltf_compression.cpp
  src/io/gltf_resources.cpp
  src/io/png_codec.cpp
  src/io/oiio_loader.cpp
  src/speech/espeak_engine.cpp
  src/speech/lipsync.cpp
  src/speech/animation_sound.cpp
  src/speech/phone_sets.cpp
  src/speech/recognizer.cpp
  src/speech/timing_import.cpp
  src/speech/recorded_speech.cpp
  src/audio/wav.cpp
  src/video/webm_writer.cpp
)
add_library(mien::core ALIAS mien_core)
target_include_directories(mien_core
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${LIBYUV_INCLUDE_DIR})
target_compile_definitions(mien_core PRIVATE MIEN_SOURCE_DATA_DIR="${MIEN_SOURCE_DATA_DIR}")
target_link_libraries(mien_core
  PUBLIC glm::glm nlohmann_json::nlohmann_json
  PRIVATE TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer draco::draco PkgConfig::ESPEAK PkgConfig::SNDFILE PkgConfig::VPX PkgConfig::OPUS PkgConfig::SAMPLERATE PkgConfig::MATROSKA mien_pocketsphinx ${LIBYUV_LIBRARY} PkgConfig::PNG PkgConfig::LIBDEFLATE GIF::GIF PkgConfig::OSMESA PkgConfig::EGL
          Threads::Threads ${CMAKE_DL_LIBS})

# The formats that need OpenImageIO, as a plugin loaded on first use (src/io/oiio_codecs.hpp):
# lib/mien/ beside bin/, in the build tree as when installed. Sanitizer builds link it in
# instead: GCC 12's LeakSanitizer crashes at exit ("Tracer caught signal 11") in a process that
# dlopened a library with thread-local storage, as OpenImageIO has, on Debian 12's glibc.
if(MIEN_SANITIZE)
  target_sources(mien_core PRIVATE src/io/oiio_plugin.cpp)
  target_compile_definitions(mien_core PRIVATE MIEN_OIIO_LINKED)
  target_link_libraries(mien_core PRIVATE PkgConfig::OIIO)
else()
  add_library(mien_oiio MODULE src/io/oiio_plugin.cpp)
  target_include_directories(mien_oiio PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(mien_oiio PRIVATE PkgConfig::OIIO glm::glm)
  set_target_properties(mien_oiio PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/mien)
  add_dependencies(mien_core mien_oiio)
  install(TARGETS mien_oiio LIBRARY DESTINATION lib/mien COMPONENT runtime)
endif()

# Internal headers (src/) for the asset tool, which shares the glTF helpers.
add_library(mien_core_internal INTERFACE)
target_include_directories(mien_core_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# The deformation inner loops gain ~12% from -O3's vectoriser (docs/performance.md); Debug
# builds stay unoptimised.
set_source_files_properties(src/model/deform.cpp PROPERTIES COMPILE_OPTIONS "$<$<NOT:$<CONFIG:Debug>>:-O3>;-fno-math-errno")
