// The `mien` subcommands. Each registers its options on the CLI11 app and returns the function
// that runs it; the function returns the process exit code.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

namespace mien::cli {

using Command = std::function<int()>;

Command add_info_command(CLI::App& app);
Command add_render_command(CLI::App& app);
Command add_sample_command(CLI::App& app);
Command add_export_command(CLI::App& app);
Command add_plot_command(CLI::App& app);
Command add_import_command(CLI::App& app);
Command add_speak_command(CLI::App& app);
Command add_voices_command(CLI::App& app);
Command add_speech_worker_command(CLI::App& app);
// Makes this process run libespeak-ng in a `mien speech-worker` child (mien/speech/speech.hpp).
void use_speech_worker();
Command add_serve_command(CLI::App& app);
Command add_backup_command(CLI::App& app);
Command add_migrate_command(CLI::App& app);

}  // namespace mien::cli
