#include "server/store.h"

#include <sys/statvfs.h>

#include <filesystem>

namespace capture::server {
namespace {

constexpr const char* kSchema = R"(
CREATE TABLE IF NOT EXISTS runs (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  request_id TEXT,
  state INTEGER NOT NULL,
  scenario BLOB NOT NULL,
  scenario_name TEXT NOT NULL DEFAULT '',
  create_time_ns INTEGER NOT NULL,
  start_time_ns INTEGER NOT NULL DEFAULT 0,
  end_time_ns INTEGER NOT NULL DEFAULT 0,
  failure TEXT NOT NULL DEFAULT '',
  summary BLOB NOT NULL DEFAULT x'',
  attempts INTEGER NOT NULL DEFAULT 0,
  sim_time REAL NOT NULL DEFAULT 0,
  owner TEXT NOT NULL DEFAULT ''
);
CREATE UNIQUE INDEX IF NOT EXISTS runs_request_id ON runs(request_id) WHERE request_id IS NOT NULL AND request_id != '';
CREATE INDEX IF NOT EXISTS runs_state ON runs(state, seq);
CREATE TABLE IF NOT EXISTS chunks (
  run_id TEXT NOT NULL,
  idx INTEGER NOT NULL,
  csv BLOB NOT NULL,
  PRIMARY KEY (run_id, idx)
) WITHOUT ROWID;
)";

constexpr const char* kColumns =
    "id, seq, request_id, state, scenario, scenario_name, create_time_ns, start_time_ns, end_time_ns, failure, summary, "
    "attempts, sim_time, owner";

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

std::string col_text(sqlite3_stmt* st, int i) {
  const void* p = sqlite3_column_blob(st, i);
  const int n = sqlite3_column_bytes(st, i);
  return p ? std::string(static_cast<const char*>(p), static_cast<std::size_t>(n)) : std::string();
}

}  // namespace

const char* to_string(RunStateCode s) {
  switch (s) {
    case RunStateCode::kQueued: return "QUEUED";
    case RunStateCode::kRunning: return "RUNNING";
    case RunStateCode::kDone: return "DONE";
    case RunStateCode::kFailed: return "FAILED";
    case RunStateCode::kCancelled: return "CANCELLED";
  }
  return "?";
}

bool is_terminal(RunStateCode s) {
  return s == RunStateCode::kDone || s == RunStateCode::kFailed || s == RunStateCode::kCancelled;
}

std::unique_ptr<Store> Store::open(const std::string& data_dir, Sync sync, std::string& error) {
  std::error_code ec;
  std::filesystem::create_directories(data_dir, ec);
  if (ec) {
    error = "cannot create data dir " + data_dir + ": " + ec.message();
    return nullptr;
  }
  std::unique_ptr<Store> s(new Store);
  s->dir_ = data_dir;
  const std::string path = (std::filesystem::path(data_dir) / "capture.db").string();
  if (sqlite3_open_v2(path.c_str(), &s->db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    error = "cannot open " + path + ": " + (s->db_ ? sqlite3_errmsg(s->db_) : "out of memory");
    return nullptr;
  }
  sqlite3_busy_timeout(s->db_, 5000);
  const std::string pragmas = std::string("PRAGMA journal_mode=WAL; PRAGMA synchronous=") +
                              (sync == Sync::kFull ? "FULL" : "NORMAL") + "; PRAGMA foreign_keys=ON;";
  if (!s->exec(pragmas.c_str()) || !s->exec(kSchema)) {
    error = "cannot initialise " + path + ": " + s->last_error_;
    return nullptr;
  }
  // Stores made before runs had owners get the column (schema migration).
  bool has_owner = false;
  {
    Stmt ti(s->db_, "PRAGMA table_info(runs)");
    while (ti.step() == SQLITE_ROW) has_owner |= col_text(ti.s, 1) == "owner";
  }
  if (!has_owner && !s->exec("ALTER TABLE runs ADD COLUMN owner TEXT NOT NULL DEFAULT ''")) {
    error = "cannot initialise " + path + ": " + s->last_error_;
    return nullptr;
  }
  // Reads on their own connection (WAL: readers never wait for the writer).
  if (sqlite3_open_v2(path.c_str(), &s->rdb_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_FULLMUTEX, nullptr) != SQLITE_OK) {
    error = "cannot open a read connection to " + path;
    return nullptr;
  }
  sqlite3_busy_timeout(s->rdb_, 5000);
  sqlite3_exec(s->rdb_, "PRAGMA query_only=ON", nullptr, nullptr, nullptr);
  return s;
}

Store::~Store() {
  if (rdb_) sqlite3_close(rdb_);
  if (db_) sqlite3_close(db_);
}

bool Store::end_transaction(bool ok) {
  // COMMIT can fail too (a full disk shows there in WAL mode): never leave the
  // writer inside a transaction, or later "committed" inserts would not be.
  if (ok && exec("COMMIT")) return true;
  if (!sqlite3_get_autocommit(db_)) {
    const std::string why = last_error_;
    exec("ROLLBACK");
    last_error_ = why;
  }
  return false;
}

bool Store::exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    last_error_ = err ? err : "sqlite error";
    sqlite3_free(err);
    return false;
  }
  return true;
}

RunRecord Store::row(sqlite3_stmt* st) {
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
  return r;
}

bool Store::insert(RunRecord& r, std::string& error) {
  std::lock_guard lk(mu_);
  // SQLite keeps writing through its open descriptors after the data dir is
  // remounted read-only: ask the file system, so new work is refused at once.
  struct statvfs fs {};
  if (statvfs(dir_.c_str(), &fs) == 0 && (fs.f_flag & ST_RDONLY)) {
    error = "the data dir " + dir_ + " is mounted read-only";
    last_error_ = error;
    last_code_ = SQLITE_READONLY;
    return false;
  }
  Stmt st(db_, "INSERT INTO runs (id, request_id, state, scenario, scenario_name, create_time_ns, owner) VALUES (?,?,?,?,?,?,?)");
  st.text(1, r.id).blob(4, r.scenario).text(5, r.scenario_name).i64(6, r.create_time_ns).text(7, r.owner);
  if (r.request_id.empty()) sqlite3_bind_null(st.s, 2);
  else st.text(2, r.request_id);
  sqlite3_bind_int(st.s, 3, static_cast<int>(r.state));
  if (!st.done()) {
    error = sqlite3_errmsg(db_);
    last_error_ = error;
    last_code_ = sqlite3_errcode(db_) & 0xff;
    return false;
  }
  r.seq = sqlite3_last_insert_rowid(db_);
  return true;
}

std::optional<RunRecord> Store::get(const std::string& id) {
  std::lock_guard lk(rmu_);
  Stmt st(rdb_, std::string("SELECT ") + kColumns + " FROM runs WHERE id = ?");
  st.text(1, id);
  if (st.step() != SQLITE_ROW) return std::nullopt;
  return row(st.s);
}

std::optional<RunRecord> Store::find_by_request_id(const std::string& request_id) {
  std::lock_guard lk(rmu_);
  Stmt st(rdb_, std::string("SELECT ") + kColumns + " FROM runs WHERE request_id = ?");
  st.text(1, request_id);
  if (st.step() != SQLITE_ROW) return std::nullopt;
  return row(st.s);
}

std::vector<RunRecord> Store::list(int state, std::int64_t before_seq, int limit) {
  std::lock_guard lk(rmu_);
  Stmt st(rdb_, std::string("SELECT ") + kColumns +
                   " FROM runs WHERE (?1 = 0 OR state = ?1) AND (?2 = 0 OR seq < ?2) ORDER BY seq DESC LIMIT ?3");
  st.i64(1, state).i64(2, before_seq).i64(3, limit);
  std::vector<RunRecord> out;
  while (st.step() == SQLITE_ROW) out.push_back(row(st.s));
  return out;
}

std::vector<RunRecord> Store::unfinished() {
  std::lock_guard lk(rmu_);
  Stmt st(rdb_, std::string("SELECT ") + kColumns + " FROM runs WHERE state IN (1, 2) ORDER BY seq ASC");
  std::vector<RunRecord> out;
  while (st.step() == SQLITE_ROW) out.push_back(row(st.s));
  return out;
}

bool Store::mark_running(const std::string& id, std::int64_t start_ns, int attempts) {
  std::lock_guard lk(mu_);
  Stmt st(db_, "UPDATE runs SET state = 2, start_time_ns = ?, attempts = ? WHERE id = ? AND state = 1");
  st.i64(1, start_ns).i64(2, attempts).text(3, id);
  if (st.done() && sqlite3_changes(db_) == 1) return true;
  last_error_ = sqlite3_errmsg(db_);
  return false;
}

bool Store::requeue(const std::string& id) {
  std::lock_guard lk(mu_);
  if (!exec("BEGIN IMMEDIATE")) return false;
  Stmt del(db_, "DELETE FROM chunks WHERE run_id = ?");
  del.text(1, id);
  Stmt up(db_, "UPDATE runs SET state = 1 WHERE id = ? AND state IN (1, 2)");
  up.text(1, id);
  const bool ok = del.done() && up.done();
  if (!ok) last_error_ = sqlite3_errmsg(db_);
  return end_transaction(ok);
}

bool Store::append_chunk(const std::string& id, int index, const std::string& csv) {
  std::lock_guard lk(mu_);
  Stmt st(db_, "INSERT OR REPLACE INTO chunks (run_id, idx, csv) VALUES (?,?,?)");
  st.text(1, id).i64(2, index).blob(3, csv);
  if (!st.done()) {
    last_error_ = sqlite3_errmsg(db_);
    return false;
  }
  return true;
}

bool Store::finish(const std::string& id, RunStateCode state, std::int64_t end_ns, const std::string& summary,
                   const std::string& failure, double sim_time, int last_index, const std::string& last_chunk) {
  std::lock_guard lk(mu_);
  if (!exec("BEGIN IMMEDIATE")) return false;
  bool ok = true;
  if (!last_chunk.empty()) {
    Stmt c(db_, "INSERT OR REPLACE INTO chunks (run_id, idx, csv) VALUES (?,?,?)");
    c.text(1, id).i64(2, last_index).blob(3, last_chunk);
    ok = c.done();
  }
  if (ok) {
    Stmt st(db_, "UPDATE runs SET state = ?, end_time_ns = ?, summary = ?, failure = ?, sim_time = ? WHERE id = ?");
    st.i64(1, static_cast<int>(state)).i64(2, end_ns).blob(3, summary).text(4, failure).real(5, sim_time).text(6, id);
    ok = st.done();
  }
  if (!ok) last_error_ = sqlite3_errmsg(db_);
  return end_transaction(ok);
}

bool Store::cancel_queued(const std::string& id, std::int64_t end_ns) {
  std::lock_guard lk(mu_);
  Stmt st(db_, "UPDATE runs SET state = 5, end_time_ns = ? WHERE id = ? AND state = 1");
  st.i64(1, end_ns).text(2, id);
  return st.done() && sqlite3_changes(db_) == 1;
}

bool Store::read_chunks(const std::string& id, const std::function<bool(const std::string&)>& f) {
  // One chunk per query, so a slow reader never holds the store.
  for (int idx = 0;; ++idx) {
    std::string chunk;
    {
      std::lock_guard lk(rmu_);
      Stmt st(rdb_, "SELECT csv FROM chunks WHERE run_id = ? AND idx = ?");
      st.text(1, id).i64(2, idx);
      if (st.step() != SQLITE_ROW) return idx > 0;
      chunk = col_text(st.s, 0);
    }
    if (!f(chunk)) return true;
  }
}

bool Store::integrity_check(std::string& detail) {
  std::lock_guard lk(mu_);
  Stmt st(db_, "PRAGMA integrity_check");
  detail.clear();
  while (st.step() == SQLITE_ROW) detail += col_text(st.s, 0);
  return detail == "ok";
}

}  // namespace capture::server
