find_package(benchmark REQUIRED)

add_executable(mien_bench_deform deform_bench.cpp bench_support.cpp)
target_link_libraries(mien_bench_deform PRIVATE mien_core benchmark::benchmark)

add_executable(mien_bench_render render_bench.cpp bench_support.cpp)
target_link_libraries(mien_bench_render PRIVATE mien_core mien_core_internal benchmark::benchmark PkgConfig::OIIO)

add_executable(mien_bench_animation animation_bench.cpp bench_support.cpp)
target_link_libraries(mien_bench_animation PRIVATE mien_core benchmark::benchmark)

add_executable(mien_bench_speech speech_bench.cpp bench_support.cpp)
target_link_libraries(mien_bench_speech PRIVATE mien_core benchmark::benchmark)

add_executable(mien_bench_video video_bench.cpp bench_support.cpp)
target_link_libraries(mien_bench_video PRIVATE mien_core benchmark::benchmark)

add_executable(mien_bench_recognition recognition_bench.cpp bench_support.cpp)
target_link_libraries(mien_bench_recognition PRIVATE mien_core)
