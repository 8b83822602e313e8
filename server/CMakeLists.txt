add_executable(mien
  main.cpp
  cli/cli_common.cpp
  cli/info_command.cpp
  cli/render_command.cpp
  cli/frame_options.cpp
  cli/animation_commands.cpp
)
target_include_directories(mien PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mien PRIVATE mien_core CLI11::CLI11)
