// The SQLite store's runs: inserts, reads, the unfenced writes of one
// server owning every run, and the trajectory chunks.
#include "server/store_sqlite.h"

#include <sys/statvfs.h>

#include "server/sqlite/sql.h"

namespace capture::server {

using namespace sqlite;

bool sqlite::insert_run(sqlite3* db, RunRecord& r, std::int64_t version) {
  Stmt st(db, "INSERT INTO runs (id, request_id, state, scenario, scenario_name, create_time_ns, owner, robot_kind, "
              "joint_count, sweep_id, sweep_point, sweep_solver, version) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?)");
  st.i64(13, version);
  st.text(1, r.id).blob(4, r.scenario).text(5, r.scenario_name).i64(6, r.create_time_ns).text(7, r.owner);
  st.text(8, r.robot_kind);
  sqlite3_bind_int(st.s, 9, r.joint_count);
  st.text(10, r.sweep_id).i64(11, r.sweep_point).i64(12, r.sweep_solver);
  if (r.request_id.empty()) sqlite3_bind_null(st.s, 2);
  else st.text(2, r.request_id);
  sqlite3_bind_int(st.s, 3, static_cast<int>(r.state));
  if (!st.done()) return false;
  r.seq = sqlite3_last_insert_rowid(db);
  r.version = version;
  return true;
}

RunRecord SqliteStore::row(sqlite3_stmt* st) {
  RunRecord r;
  r.id = col_text(st, 0);
  r.seq = sqlite3_column_int64(st, 1);
  r.request_id = col_text(st, 2);
  r.state = static_cast<RunStateCode>(sqlite3_column_int(st, 3));
  r.scenario = col_text(st, 4);
  r.scenario_name = col_text(st, 5);
  r.create_time_ns = sqlite3_column_int64(st, 6);
  r.start_time_ns = sqlite3_column_int64(st, 7);
  r.end_time_ns = sqlite3_column_int64(st, 8);
  r.failure = col_text(st, 9);
  r.summary = col_text(st, 10);
  r.attempts = sqlite3_column_int(st, 11);
  r.sim_time = sqlite3_column_double(st, 12);
  r.owner = col_text(st, 13);
  r.robot_kind = col_text(st, 14);
  r.joint_count = sqlite3_column_int(st, 15);
  r.sweep_id = col_text(st, 16);
  r.sweep_point = sqlite3_column_int64(st, 17);
  r.sweep_solver = sqlite3_column_int(st, 18);
  r.epoch = sqlite3_column_int64(st, 19);
  r.lease_owner = col_text(st, 20);
  r.lease_expiry_ns = sqlite3_column_int64(st, 21);
  r.version = sqlite3_column_int64(st, 22);
  r.cancel_requested = sqlite3_column_int(st, 23) != 0;
  return r;
}

bool SqliteStore::insert(RunRecord& r, std::string& error, int& code) {
  if (read_only(error, code)) return false;
  return write([&r, this](sqlite3* db) { return insert_run(db, r, next_version()); }, Lead::kInline, &error, &code);
}

bool SqliteStore::read_only(std::string& error, int& code) {
  // SQLite keeps writing through its open descriptors after the data dir is
  // remounted read-only: ask the file system, so new work is refused at once.
  struct statvfs fs {};
  if (statvfs(dir_.c_str(), &fs) != 0 || !(fs.f_flag & ST_RDONLY)) return false;
  error = "the data dir " + dir_ + " is mounted read-only";
  code = SQLITE_READONLY;
  set_error(error);
  return true;
}

std::optional<RunRecord> SqliteStore::get_where(const char* unique_key, const std::vector<std::string>& values) {
  std::lock_guard lk(rmu_);
  Stmt st(rdb_, std::string("SELECT ") + kColumns + " FROM runs WHERE " + unique_key);
  for (std::size_t i = 0; i < values.size(); ++i) st.text(static_cast<int>(i) + 1, values[i]);
  if (st.step() != SQLITE_ROW) return std::nullopt;
  return row(st.s);
}

std::optional<RunRecord> SqliteStore::get(const std::string& id) { return get_where("id = ?", {id}); }

std::optional<RunRecord> SqliteStore::find_by_request_id(const std::string& owner, const std::string& request_id) {
  return get_where("owner = ? AND request_id = ?", {owner, request_id});
}

double SqliteStore::free_bytes() const {
  struct statvfs fs {};
  if (statvfs(dir_.c_str(), &fs) != 0) return -1.0;
  return static_cast<double>(fs.f_bavail) * static_cast<double>(fs.f_frsize);
}

std::vector<RunRecord> SqliteStore::list(int state, std::int64_t before_seq, int limit) {
  std::lock_guard lk(rmu_);
  Stmt st(rdb_, std::string("SELECT ") + kColumns +
                   " FROM runs WHERE (?1 = 0 OR state = ?1) AND (?2 = 0 OR seq < ?2) ORDER BY seq DESC LIMIT ?3");
  st.i64(1, state).i64(2, before_seq).i64(3, limit);
  std::vector<RunRecord> out;
  while (st.step() == SQLITE_ROW) out.push_back(row(st.s));
  return out;
}

std::int64_t SqliteStore::count_runs(RunStateCode state) {
  std::lock_guard lk(rmu_);
  Stmt st(rdb_, "SELECT count(*) FROM runs WHERE state = ?");
  st.i64(1, static_cast<int>(state));
  if (st.step() != SQLITE_ROW) {
    set_code(kStoreError);
    return -1;
  }
  set_code(kStoreOk);
  return sqlite3_column_int64(st.s, 0);
}

std::vector<RunRecord> SqliteStore::unfinished() {
  std::lock_guard lk(rmu_);
  Stmt st(rdb_, std::string("SELECT ") + kColumns + " FROM runs WHERE state IN (1, 2) ORDER BY seq ASC");
  std::vector<RunRecord> out;
  while (st.step() == SQLITE_ROW) out.push_back(row(st.s));
  return out;
}

bool SqliteStore::mark_running(const std::string& id, std::int64_t start_ns, int attempts) {
  return write([&](sqlite3* db) {
    Stmt st(db, "UPDATE runs SET state = 2, start_time_ns = ?, attempts = ?, epoch = epoch + 1, version = ? "
                "WHERE id = ? AND state = 1");
    st.i64(1, start_ns).i64(2, attempts).i64(3, next_version()).text(4, id);
    return st.done() && sqlite3_changes(db) == 1;
  }, Lead::kWriterThread);
}

bool SqliteStore::requeue(const std::string& id) {
  // The state first, and only for a run that has not ended (an ended run
  // keeps its trajectory). A crash before the chunks are gone leaves it
  // QUEUED with a partial trajectory, which recovery re-queues (and clears)
  // again; re-runs overwrite chunks by index in any case.
  if (!write([&](sqlite3* db) {
        Stmt up(db, "UPDATE runs SET state = 1, lease_owner = '', lease_expiry_ns = 0, version = ? "
                    "WHERE id = ? AND state IN (1, 2)");
        up.i64(1, next_version()).text(2, id);
        return up.done() && sqlite3_changes(db) == 1;
      }, Lead::kWriterThread))
    return false;
  return delete_chunks(id);
}

bool SqliteStore::delete_chunks(const std::string& id) {
  std::lock_guard tk(tmu_);
  Stmt del(tdb_, "DELETE FROM chunks WHERE run_id = ?");
  del.text(1, id);
  if (del.done()) return true;
  set_error(sqlite3_errmsg(tdb_));
  return false;
}

bool SqliteStore::append_chunk(const std::string& id, int index, const std::string& csv, bool durable) {
  std::lock_guard tk(tmu_);
  // Under --sync normal the trajectory's WAL is fsynced at checkpoints only;
  // a run's last chunk is fsynced at once (with every chunk before it, in
  // the same WAL), because the final state that follows in capture.db must
  // never survive a power loss that its trajectory does not.
  const bool bump = durable && sync_ == Sync::kNormal;
  std::string ignored;
  if (bump) exec_on(tdb_, "PRAGMA synchronous=FULL", ignored);
  Stmt st(tdb_, "INSERT OR REPLACE INTO chunks (run_id, idx, csv) VALUES (?,?,?)");
  st.text(1, id).i64(2, index);
  // SQLITE_STATIC: `csv` outlives the statement, so the chunk is not copied first.
  sqlite3_bind_blob(st.s, 3, csv.data(), static_cast<int>(csv.size()), SQLITE_STATIC);
  const bool ok = st.done();
  const std::string why = ok ? "" : sqlite3_errmsg(tdb_);
  if (bump) exec_on(tdb_, "PRAGMA synchronous=NORMAL", ignored);
  if (!ok) set_error(why);
  return ok;
}

bool SqliteStore::finish(const std::string& id, RunStateCode state, std::int64_t end_ns, const std::string& summary,
                   const std::string& failure, double sim_time, int last_index, const std::string& last_chunk) {
  // The last chunk is committed (and fsynced) before the final state, so a
  // run that reads as ended always has its whole trajectory; a crash in
  // between leaves it RUNNING (re-run on restart, deterministic).
  if (!last_chunk.empty() && !append_chunk(id, last_index, last_chunk, /*durable=*/true)) return false;
  return write([&](sqlite3* db) {
    Stmt st(db, "UPDATE runs SET state = ?, end_time_ns = ?, summary = ?, failure = ?, sim_time = ?, lease_owner = '', "
                "lease_expiry_ns = 0, version = ? WHERE id = ?");
    st.i64(1, static_cast<int>(state)).i64(2, end_ns).blob(3, summary).text(4, failure).real(5, sim_time);
    st.i64(6, next_version()).text(7, id);
    return st.done();
  }, Lead::kWriterThread);
}

bool SqliteStore::cancel_queued(const std::string& id, std::int64_t end_ns) {
  return write([&](sqlite3* db) {
    Stmt st(db, "UPDATE runs SET state = 5, end_time_ns = ?, version = ? WHERE id = ? AND state = 1");
    st.i64(1, end_ns).i64(2, next_version()).text(3, id);
    return st.done() && sqlite3_changes(db) == 1;
  }, Lead::kInline);
}

bool SqliteStore::read_chunks(const std::string& id, const std::function<bool(const std::string&)>& f) {
  // One chunk per query, so a slow reader never holds the store.
  for (int idx = 0;; ++idx) {
    std::string chunk;
    {
      std::lock_guard lk(trmu_);
      Stmt st(trdb_, "SELECT csv FROM chunks WHERE run_id = ? AND idx = ?");
      st.text(1, id).i64(2, idx);
      if (const int rc = st.step(); rc != SQLITE_ROW) {
        set_code(rc == SQLITE_DONE ? kStoreOk : rc & 0xff);  // the end, or a chunk not read (last_code)
        return idx > 0;
      }
      chunk = col_text(st.s, 0);
    }
    if (!f(chunk)) return set_code(kStoreOk), true;
  }
}

bool SqliteStore::request_cancel(const std::string& id) {
  return write([&](sqlite3* db) {
    Stmt st(db, "UPDATE runs SET cancel_requested = 1, version = ? WHERE id = ? AND state IN (1, 2)");
    st.i64(1, next_version()).text(2, id);
    return st.done() && sqlite3_changes(db) == 1;
  }, Lead::kInline);
}

std::vector<RunRecord> SqliteStore::changes_since(std::int64_t cursor, int limit) {
  return select_rows(rdb_, rmu_, std::string("SELECT ") + kColumns + " FROM runs WHERE version > ? ORDER BY version LIMIT ?",
                     [&](Stmt& st) { st.i64(1, cursor).i64(2, limit); }, [this](sqlite3_stmt* st) { return row(st); });
}

}  // namespace capture::server
