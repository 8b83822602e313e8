// `mien migrate`: copies every session, undo step, recording, model and job of one database
// into another, empty one: the way from SQLite (one server) to PostgreSQL (several replicas).
#include <cstdio>
#include <filesystem>
#include <string>

#include "cli/cli_common.hpp"
#include "cli/commands.hpp"
#include "storage/migrations.hpp"
#include "storage/store.hpp"

namespace mien::cli {

Command add_migrate_command(CLI::App& app) {
  struct Options {
    std::string from, to;
  };
  auto o = std::make_shared<Options>();
  CLI::App* c = app.add_subcommand(
      "migrate", "Copy a database into another, empty one (e.g. SQLite into PostgreSQL); stop the servers first");
  c->add_option("--from", o->from, "The database to copy: an SQLite file, or a postgresql:// URL")->required();
  c->add_option("--to", o->to, "The empty database to fill: a postgresql:// URL, or an SQLite file")->required();
  return [o] {
    if (!storage::is_postgresql_url(o->from) && !std::filesystem::is_regular_file(o->from))
      return fail("migrate: --from: no database file at " + o->from, kExitUsage);
    if (o->from == o->to) return fail("migrate: --from and --to name the same database", kExitUsage);
    // Both are brought to this build's schema first (the source as `mien serve` would).
    auto from = storage::Store::open(o->from, 1);
    if (!from.ok()) return fail("migrate: --from: " + from.error().message);
    auto to = storage::Store::open(o->to, 1);
    if (!to.ok()) return fail("migrate: --to: " + to.error().message);
    auto copied = storage::copy_database((*from)->database(), (*to)->database());
    if (!copied.ok()) return fail("migrate: " + copied.error().message);
    std::string summary;
    for (const auto& [table, rows] : *copied)
      summary += (summary.empty() ? "" : ", ") + std::to_string(rows) + " " + table;
    std::fprintf(stderr, "mien migrate: copied %s from %s to %s (schema version %d)\n", summary.c_str(),
                 (*from)->describe().c_str(), (*to)->describe().c_str(), storage::latest_schema_version());
    return 0;
  };
}

}  // namespace mien::cli
