// `mien backup`: an online copy of the SQLite database, safe while `mien serve` runs. (A
// PostgreSQL database is backed up with its own pg_dump: docs/operations.md.)
#include <cstdio>
#include <filesystem>
#include <string>

#include "cli/cli_common.hpp"
#include "cli/commands.hpp"
#include "storage/store.hpp"

namespace mien::cli {

Command add_backup_command(CLI::App& app) {
  struct Options {
    std::string data = "var";
    std::string out;
  };
  auto o = std::make_shared<Options>();
  CLI::App* c =
      app.add_subcommand("backup", "Copy the session database (a consistent snapshot, also while `mien serve` runs)");
  c->add_option("--data", o->data, "Directory of the session database (as for serve)")
      ->envname("MIEN_DATA")
      ->capture_default_str();
  c->add_option("--out", o->out, "The copy to write (an SQLite file)")->required();
  return [o] {
    const std::filesystem::path out(o->out);
    if (std::filesystem::is_directory(out)) return fail("backup: --out: " + o->out + " is a directory", kExitUsage);
    if (out.has_parent_path() && !std::filesystem::is_directory(out.parent_path()))
      return fail("backup: --out: the directory " + out.parent_path().string() + " does not exist", kExitUsage);
    const auto copied = storage::backup_sqlite(std::filesystem::path(o->data) / "mien.sqlite3", out);
    if (!copied.ok()) return fail("backup: " + copied.error().message);
    std::fprintf(stderr, "mien backup: %lld sessions copied to %s\n", static_cast<long long>(*copied), o->out.c_str());
    return 0;
  };
}

}  // namespace mien::cli
