#include "storage/database.hpp"

#include <charconv>

#include "storage/drivers.hpp"

namespace mien::storage {

const std::string& Row::text(size_t i) const {
  static const std::string empty;
  const auto& c = columns_.at(i);
  return c ? *c : empty;
}

int64_t Row::integer(size_t i) const {
  const auto& c = columns_.at(i);
  int64_t v = 0;
  if (c) std::from_chars(c->data(), c->data() + c->size(), v);
  return v;
}

bool is_postgresql_url(std::string_view where) {
  return where.starts_with("postgresql://") || where.starts_with("postgres://");
}

Result<std::unique_ptr<Database>> open_database(const std::string& where, int pool) {
  if (is_postgresql_url(where)) return open_postgresql(where, pool);
  return open_sqlite(where);
}

Status in_transaction(Connection& c, const std::function<Status()>& work) {
  if (Status s = c.begin(); !s.ok()) return s;
  Status done = work();
  if (!done.ok()) {
    c.rollback();  // the first error is the one to report
    return done;
  }
  if (Status s = c.commit(); !s.ok()) {
    c.rollback();
    return s;
  }
  return Status::success();
}

}  // namespace mien::storage
