// What the SQLite store's pieces share: the prepared-statement wrapper, the
// column lists its reads select, and the helpers every piece runs its
// statements with (server/store_sqlite.h is the store itself).
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "server/store.h"

namespace capture::server::sqlite {

constexpr const char* kColumns =
    "id, seq, request_id, state, scenario, scenario_name, create_time_ns, start_time_ns, end_time_ns, failure, summary, "
    "attempts, sim_time, owner, robot_kind, joint_count, sweep_id, sweep_point, sweep_solver, epoch, lease_owner, "
    "lease_expiry_ns, version, cancel_requested";
constexpr const char* kSweepColumns =
    "id, seq, request_id, owner, state, sweep, name, points, create_time_ns, end_time_ns, cancel_requested, statistics, samples";

/// A prepared statement that finalizes itself.
struct Stmt {
  sqlite3_stmt* s = nullptr;
  Stmt(sqlite3* db, const std::string& sql) { sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr); }
  ~Stmt() { sqlite3_finalize(s); }
  Stmt& text(int i, const std::string& v) {
    sqlite3_bind_text(s, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& blob(int i, const std::string& v) {
    sqlite3_bind_blob(s, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& i64(int i, std::int64_t v) {
    sqlite3_bind_int64(s, i, v);
    return *this;
  }
  Stmt& real(int i, double v) {
    sqlite3_bind_double(s, i, v);
    return *this;
  }
  int step() { return sqlite3_step(s); }
  bool done() { return s && step() == SQLITE_DONE; }
};

/// Runs statements that return no rows; false with `error` (SQLite's message) on failure.
inline bool exec_on(sqlite3* db, const char* sql, std::string& error) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    error = err ? err : "sqlite error";
    sqlite3_free(err);
    return false;
  }
  return true;
}

/// Column `i` of the current row as bytes (TEXT or BLOB; "" for NULL).
inline std::string col_text(sqlite3_stmt* st, int i) {
  const void* p = sqlite3_column_blob(st, i);
  const int n = sqlite3_column_bytes(st, i);
  return p ? std::string(static_cast<const char*>(p), static_cast<std::size_t>(n)) : std::string();
}

/// One row of runs (the caller commits).
bool insert_run(sqlite3* db, RunRecord& r, std::int64_t version);

/// The rows of a query on a read connection (its lock held): `bind` binds the
/// parameters, `make` turns a row into a record.
template <class Bind, class Make>
auto select_rows(sqlite3* db, std::mutex& m, const std::string& sql, Bind bind, Make make) {
  std::lock_guard lk(m);
  Stmt st(db, sql);
  bind(st);
  std::vector<decltype(make(st.s))> out;
  while (st.step() == SQLITE_ROW) out.push_back(make(st.s));
  return out;
}

}  // namespace capture::server::sqlite
