#include <cstdio>

#include "cli/cli_common.hpp"
#include "cli/commands.hpp"
#include "mien/io/model_json.hpp"

namespace mien::cli {

Command add_info_command(CLI::App& app) {
  CLI::App* command = app.add_subcommand("info", "Print the face model as JSON: parameters, surfaces, counts");
  return [command]() {
    (void)command;
    auto loaded = load_default_model();
    if (!loaded.ok()) return fail(loaded.error().message);
    nlohmann::json info = describe_model(*loaded->model);
    info["expressions"] = describe_expressions(*loaded->model, loaded->expressions);
    std::printf("%s\n", info.dump(2).c_str());
    return 0;
  };
}

}  // namespace mien::cli
