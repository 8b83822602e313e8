// The schema, as numbered migrations applied in order on both databases; schema_version holds
// the ones a database has. A newer server upgrades an older database when it opens it; an
// older server refuses a newer database instead of writing what it does not understand.
#pragma once

#include "storage/database.hpp"

namespace mien::storage {

// The schema version this build writes.
int latest_schema_version();
// Applies what is missing, each migration in a transaction of its own; with several replicas
// starting at once, one applies them and the others wait for it (PostgreSQL: an advisory lock).
Status migrate(Database& db);
// The version a database is at (0: empty).
Result<int> schema_version(Connection& c);

}  // namespace mien::storage
