// The SQLite store's sweeps: a sweep and its samples inserted in one
// transaction, their reads, counts and cancellation, and the sweep's end.
#include "server/store_sqlite.h"

#include "server/sqlite/sql.h"

namespace capture::server {

using namespace sqlite;

SweepRecord SqliteStore::sweep_row(sqlite3_stmt* st) {
  SweepRecord s;
  s.id = col_text(st, 0);
  s.seq = sqlite3_column_int64(st, 1);
  s.request_id = col_text(st, 2);
  s.owner = col_text(st, 3);
  s.state = static_cast<RunStateCode>(sqlite3_column_int(st, 4));
  s.sweep = col_text(st, 5);
  s.name = col_text(st, 6);
  s.points = sqlite3_column_int64(st, 7);
  s.create_time_ns = sqlite3_column_int64(st, 8);
  s.end_time_ns = sqlite3_column_int64(st, 9);
  s.cancel_requested = sqlite3_column_int(st, 10) != 0;
  s.statistics = col_text(st, 11);
  s.samples = sqlite3_column_int64(st, 12);
  return s;
}

bool SqliteStore::insert_sweep(SweepRecord& s, std::vector<RunRecord>& runs, std::string& error, int& code) {
  if (read_only(error, code)) return false;
  // One write: inside its batch's transaction (a savepoint), or autocommitted
  // alone, which for several statements needs a transaction of its own.
  std::string why;  // the failed statement's error, kept across a rollback of our own
  int why_code = 0;
  const bool ok = write(
      [&s, &runs, &why, &why_code, this](sqlite3* db) {
        const bool own = sqlite3_get_autocommit(db) != 0;
        std::string ignored;
        why.clear();
        if (own && !exec_on(db, "BEGIN IMMEDIATE", ignored)) return false;
        auto body = [&] {
          Stmt st(db, "INSERT INTO sweeps (id, request_id, owner, state, sweep, name, points, create_time_ns, samples) "
                      "VALUES (?,?,?,?,?,?,?,?,?)");
          st.text(1, s.id).text(3, s.owner).blob(5, s.sweep).text(6, s.name).i64(7, s.points).i64(8, s.create_time_ns);
          st.i64(9, s.samples);
          if (s.request_id.empty()) sqlite3_bind_null(st.s, 2);
          else st.text(2, s.request_id);
          sqlite3_bind_int(st.s, 4, static_cast<int>(s.state));
          if (!st.done()) return false;
          s.seq = sqlite3_last_insert_rowid(db);
          for (RunRecord& r : runs)
            if (!insert_run(db, r, next_version())) return false;
          return true;
        };
        bool done = body();
        if (done && own && !exec_on(db, "COMMIT", ignored)) done = false;
        if (done) return true;
        why = sqlite3_errmsg(db);
        why_code = sqlite3_errcode(db) & 0xff;
        if (own && !sqlite3_get_autocommit(db)) exec_on(db, "ROLLBACK", ignored);
        return false;
      },
      Lead::kInline, &error, &code);
  if (!ok && !why.empty() && why_code != SQLITE_OK) {
    error = why;
    code = why_code;
    set_error(why);
  }
  return ok;
}

std::optional<SweepRecord> SqliteStore::get_sweep_where(const char* unique_key, const std::vector<std::string>& values) {
  auto rows = sweeps_where(std::string(unique_key) + " LIMIT 1", [&](Stmt& st) {
    for (std::size_t i = 0; i < values.size(); ++i) st.text(static_cast<int>(i) + 1, values[i]);
  });
  if (rows.empty()) return std::nullopt;
  return std::move(rows.front());
}

template <class Bind>
std::vector<SweepRecord> SqliteStore::sweeps_where(const std::string& where, Bind bind) {
  return select_rows(rdb_, rmu_, std::string("SELECT ") + kSweepColumns + " FROM sweeps WHERE " + where, bind,
                     [this](sqlite3_stmt* st) { return sweep_row(st); });
}

std::optional<SweepRecord> SqliteStore::get_sweep(const std::string& id) { return get_sweep_where("id = ?", {id}); }

std::optional<SweepRecord> SqliteStore::find_sweep_by_request_id(const std::string& owner, const std::string& request_id) {
  return get_sweep_where("owner = ? AND request_id = ?", {owner, request_id});
}

std::vector<SweepRecord> SqliteStore::list_sweeps(std::int64_t before_seq, int limit) {
  return sweeps_where("(?1 = 0 OR seq < ?1) ORDER BY seq DESC LIMIT ?2", [&](Stmt& st) { st.i64(1, before_seq).i64(2, limit); });
}

std::vector<SweepRecord> SqliteStore::unfinished_sweeps() {
  return sweeps_where("state IN (1, 2) ORDER BY seq ASC", [](Stmt&) {});
}

std::vector<SweepSampleRecord> SqliteStore::sweep_samples(const std::string& sweep_id) {
  std::lock_guard lk(rmu_);
  Stmt st(rdb_, "SELECT id, sweep_point, state, summary, failure, sweep_solver FROM runs WHERE sweep_id = ? AND sweep_id != '' "
                "ORDER BY sweep_point ASC, sweep_solver ASC");
  st.text(1, sweep_id);
  std::vector<SweepSampleRecord> out;
  while (st.step() == SQLITE_ROW) {
    SweepSampleRecord r;
    r.run_id = col_text(st.s, 0);
    r.point = sqlite3_column_int64(st.s, 1);
    r.state = static_cast<RunStateCode>(sqlite3_column_int(st.s, 2));
    r.summary = col_text(st.s, 3);
    r.failure = col_text(st.s, 4);
    r.solver = sqlite3_column_int(st.s, 5);
    out.push_back(std::move(r));
  }
  return out;
}

std::array<std::int64_t, 6> SqliteStore::sweep_counts(const std::string& sweep_id) {
  std::lock_guard lk(rmu_);
  Stmt st(rdb_, "SELECT state, count(*) FROM runs WHERE sweep_id = ? AND sweep_id != '' GROUP BY state");
  st.text(1, sweep_id);
  std::array<std::int64_t, 6> n{};
  while (st.step() == SQLITE_ROW) {
    const int state = sqlite3_column_int(st.s, 0);
    if (state >= 1 && state <= 5) n[static_cast<std::size_t>(state)] = sqlite3_column_int64(st.s, 1);
  }
  return n;
}

std::vector<RunRecord> SqliteStore::list_sweep_runs(const std::string& sweep_id, int state, std::int64_t before_seq, int limit) {
  return select_rows(rdb_, rmu_,
                     std::string("SELECT ") + kColumns +
                         " FROM runs WHERE sweep_id = ?4 AND sweep_id != '' AND (?1 = 0 OR state = ?1) AND (?2 = 0 OR seq < ?2) "
                         "ORDER BY seq DESC LIMIT ?3",
                     [&](Stmt& st) { st.i64(1, state).i64(2, before_seq).i64(3, limit).text(4, sweep_id); },
                     [this](sqlite3_stmt* st) { return row(st); });
}

bool SqliteStore::request_sweep_cancel(const std::string& id) {
  return write([&](sqlite3* db) {
    Stmt st(db, "UPDATE sweeps SET cancel_requested = 1 WHERE id = ? AND state IN (1, 2)");
    st.text(1, id);
    return st.done() && sqlite3_changes(db) == 1;
  }, Lead::kInline);
}

bool SqliteStore::cancel_queued_many(const std::vector<std::string>& ids, std::int64_t end_ns, std::vector<std::string>& cancelled) {
  std::vector<std::string> changed;
  const bool ok = write([&](sqlite3* db) {
    changed.clear();
    for (const std::string& id : ids) {
      Stmt st(db, "UPDATE runs SET state = 5, end_time_ns = ?, version = ? WHERE id = ? AND state = 1");
      st.i64(1, end_ns).i64(2, next_version()).text(3, id);
      if (!st.done()) return false;
      if (sqlite3_changes(db) == 1) changed.push_back(id);
    }
    return true;
  }, Lead::kInline);
  if (ok) cancelled = std::move(changed);
  return ok;
}

bool SqliteStore::finish_sweep(const std::string& id, RunStateCode state, std::int64_t end_ns, const std::string& statistics) {
  return write([&](sqlite3* db) {
    Stmt st(db, "UPDATE sweeps SET state = ?, end_time_ns = ?, statistics = ? WHERE id = ? AND state IN (1, 2)");
    st.i64(1, static_cast<int>(state)).i64(2, end_ns).blob(3, statistics).text(4, id);
    return st.done() && sqlite3_changes(db) == 1;
  }, Lead::kWriterThread);
}

}  // namespace capture::server
