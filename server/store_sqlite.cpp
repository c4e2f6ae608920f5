#include "server/store_sqlite.h"

#include <pthread.h>
#include <sys/statvfs.h>

#include <chrono>
#include <algorithm>
#include <filesystem>
#include <utility>

namespace capture::server {
namespace {

/// WAL sizes [pages of 4 KiB] past which the checkpointer folds a file's WAL
/// back. The first commit after a checkpoint restarts the WAL and fsyncs its
/// header, inside that commit: capture.db is checkpointed seldom (every 64
/// MiB, ~16 s at 100 submissions/s), so few submissions pay it;
/// trajectories.db, written in large chunks by the workers only, at
/// SQLite's default.
constexpr int kRunsCheckpointPages = 16384;
constexpr int kTrajectoryCheckpointPages = 1000;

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
  owner TEXT NOT NULL DEFAULT '',
  robot_kind TEXT NOT NULL DEFAULT 'planar',
  joint_count INTEGER NOT NULL DEFAULT 0,
  sweep_id TEXT NOT NULL DEFAULT '',
  sweep_point INTEGER NOT NULL DEFAULT 0,
  sweep_solver INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX IF NOT EXISTS runs_state ON runs(state, seq);
CREATE TABLE IF NOT EXISTS sweeps (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  request_id TEXT,
  owner TEXT NOT NULL DEFAULT '',
  state INTEGER NOT NULL,
  sweep BLOB NOT NULL,
  name TEXT NOT NULL DEFAULT '',
  points INTEGER NOT NULL,
  samples INTEGER NOT NULL,
  create_time_ns INTEGER NOT NULL,
  end_time_ns INTEGER NOT NULL DEFAULT 0,
  cancel_requested INTEGER NOT NULL DEFAULT 0,
  statistics BLOB NOT NULL DEFAULT x''
);
CREATE UNIQUE INDEX IF NOT EXISTS sweeps_owner_request_id ON sweeps(owner, request_id)
  WHERE request_id IS NOT NULL AND request_id != '';
)";

/// Issue 19: a sweep's samples by point (after the migration that adds the columns).
constexpr const char* kSweepIndex =
    "CREATE INDEX IF NOT EXISTS runs_sweep ON runs(sweep_id, sweep_point) WHERE sweep_id != ''";

constexpr const char* kSweepColumns =
    "id, seq, request_id, owner, state, sweep, name, points, create_time_ns, end_time_ns, cancel_requested, statistics, samples";

/// Idempotency keys are per owner. Stores made before held one key space
/// (index runs_request_id): its keys are unique per owner too, so the new
/// index always builds; one transaction, safe to repeat.
constexpr const char* kRequestIdIndex = R"(
BEGIN;
DROP INDEX IF EXISTS runs_request_id;
CREATE UNIQUE INDEX IF NOT EXISTS runs_owner_request_id ON runs(owner, request_id)
  WHERE request_id IS NOT NULL AND request_id != '';
COMMIT;
)";

/// Trajectories live in a file of their own (trajectories.db): their large
/// writes then never hold the runs file's write lock, which submissions need.
constexpr const char* kTrajectorySchema = R"(
CREATE TABLE IF NOT EXISTS chunks (
  run_id TEXT NOT NULL,
  idx INTEGER NOT NULL,
  csv BLOB NOT NULL,
  PRIMARY KEY (run_id, idx)
) WITHOUT ROWID;
)";

constexpr const char* kColumns =
    "id, seq, request_id, state, scenario, scenario_name, create_time_ns, start_time_ns, end_time_ns, failure, summary, "
    "attempts, sim_time, owner, robot_kind, joint_count, sweep_id, sweep_point, sweep_solver, epoch, lease_owner, "
    "lease_expiry_ns, version, cancel_requested";

/// Issue 22 (schema version 1): leases, fencing epochs and the change counter.
constexpr int kSchemaVersion = 1;
constexpr const char* kLeaseColumns[][2] = {
    {"epoch", "ALTER TABLE runs ADD COLUMN epoch INTEGER NOT NULL DEFAULT 0"},
    {"lease_owner", "ALTER TABLE runs ADD COLUMN lease_owner TEXT NOT NULL DEFAULT ''"},
    {"lease_expiry_ns", "ALTER TABLE runs ADD COLUMN lease_expiry_ns INTEGER NOT NULL DEFAULT 0"},
    {"version", "ALTER TABLE runs ADD COLUMN version INTEGER NOT NULL DEFAULT 0"},
    {"cancel_requested", "ALTER TABLE runs ADD COLUMN cancel_requested INTEGER NOT NULL DEFAULT 0"},
};
constexpr const char* kVersionIndex = "CREATE INDEX IF NOT EXISTS runs_version ON runs(version)";

std::int64_t wall_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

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

bool exec_on(sqlite3* db, const char* sql, std::string& error) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    error = err ? err : "sqlite error";
    sqlite3_free(err);
    return false;
  }
  return true;
}

std::string col_text(sqlite3_stmt* st, int i) {
  const void* p = sqlite3_column_blob(st, i);
  const int n = sqlite3_column_bytes(st, i);
  return p ? std::string(static_cast<const char*>(p), static_cast<std::size_t>(n)) : std::string();
}

/// One row of runs (the caller commits).
bool insert_run(sqlite3* db, RunRecord& r, std::int64_t version) {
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

}  // namespace

std::unique_ptr<SqliteStore> SqliteStore::open(const std::string& data_dir, Sync sync, std::string& error) {
  std::error_code ec;
  std::filesystem::create_directories(data_dir, ec);
  if (ec) {
    error = "cannot create data dir " + data_dir + ": " + ec.message();
    return nullptr;
  }
  std::unique_ptr<SqliteStore> s(new SqliteStore);
  s->dir_ = data_dir;
  s->sync_ = sync;
  const std::string path = (std::filesystem::path(data_dir) / "capture.db").string();
  const std::string tpath = (std::filesystem::path(data_dir) / "trajectories.db").string();
  const std::string pragmas = std::string("PRAGMA journal_mode=WAL; PRAGMA synchronous=") +
                              (sync == Sync::kFull ? "FULL" : "NORMAL") + ";";
  auto open_conn = [&](const std::string& file, sqlite3*& db, bool create, const char* role) {
    const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_FULLMUTEX | (create ? SQLITE_OPEN_CREATE : 0);
    if (sqlite3_open_v2(file.c_str(), &db, flags, nullptr) != SQLITE_OK) {
      error = std::string("cannot open ") + role + " connection to " + file + ": " +
              (db ? sqlite3_errmsg(db) : "out of memory");
      return false;
    }
    sqlite3_busy_timeout(db, 5000);
    return true;
  };
  auto init = [&](sqlite3* db, const std::string& file, const std::string& sql) {
    if (exec_on(db, sql.c_str(), s->last_error_)) return true;
    error = "cannot initialise " + file + ": " + s->last_error_;
    return false;
  };
  std::string quoted;  // tpath as an SQL string literal's body
  for (char c : tpath) quoted += c == '\'' ? std::string("''") : std::string(1, c);
  if (!open_conn(path, s->db_, true, "a write") || !init(s->db_, path, pragmas + kSchema)) return nullptr;
  // Stores made before runs had owners get the column (schema migration).
  bool has_owner = false, has_robot = false, has_sweep = false, old_chunks = false;
  {
    Stmt ti(s->db_, "PRAGMA table_info(runs)");
    while (ti.step() == SQLITE_ROW) {
      has_owner |= col_text(ti.s, 1) == "owner";
      has_robot |= col_text(ti.s, 1) == "robot_kind";
      has_sweep |= col_text(ti.s, 1) == "sweep_id";
    }
    Stmt tc(s->db_, "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'chunks'");
    old_chunks = tc.step() == SQLITE_ROW;
  }
  if (!has_owner && !init(s->db_, path, "ALTER TABLE runs ADD COLUMN owner TEXT NOT NULL DEFAULT ''")) return nullptr;
  // Issue 17: the robot of each run (stores made before held planar runs only).
  if (!has_robot && !init(s->db_, path,
                          "BEGIN; ALTER TABLE runs ADD COLUMN robot_kind TEXT NOT NULL DEFAULT 'planar'; "
                          "ALTER TABLE runs ADD COLUMN joint_count INTEGER NOT NULL DEFAULT 0; COMMIT;"))
    return nullptr;
  // Issue 19: each run's sweep (stores made before held runs submitted alone).
  if (!has_sweep && !init(s->db_, path,
                          "BEGIN; ALTER TABLE runs ADD COLUMN sweep_id TEXT NOT NULL DEFAULT ''; "
                          "ALTER TABLE runs ADD COLUMN sweep_point INTEGER NOT NULL DEFAULT 0; "
                          "ALTER TABLE runs ADD COLUMN sweep_solver INTEGER NOT NULL DEFAULT 0; COMMIT;"))
    return nullptr;
  if (!init(s->db_, path, kSweepIndex)) return nullptr;
  // Issue 22: schema version 1 (leases). Each column is added only if
  // missing, in one transaction with the version, so a crash halfway is
  // redone whole.
  {
    int user_version = 0;
    {
      Stmt uv(s->db_, "PRAGMA user_version");
      if (uv.step() == SQLITE_ROW) user_version = sqlite3_column_int(uv.s, 0);
    }
    if (user_version > kSchemaVersion) {
      error = path + " has schema version " + std::to_string(user_version) + ", newer than this server's (" +
              std::to_string(kSchemaVersion) + "): upgrade the server";
      return nullptr;
    }
    if (user_version < kSchemaVersion) {
      std::vector<std::string> have;
      {
        Stmt ti(s->db_, "PRAGMA table_info(runs)");
        while (ti.step() == SQLITE_ROW) have.push_back(col_text(ti.s, 1));
      }
      std::string sql = "BEGIN IMMEDIATE; ";
      for (const auto& c : kLeaseColumns)
        if (std::find(have.begin(), have.end(), c[0]) == have.end()) sql += std::string(c[1]) + "; ";
      sql += std::string(kVersionIndex) + "; UPDATE runs SET version = seq WHERE version = 0; PRAGMA user_version = " +
             std::to_string(kSchemaVersion) + "; COMMIT;";
      if (!init(s->db_, path, sql)) return nullptr;
    }
    Stmt mv(s->db_, "SELECT coalesce(max(version), 0) FROM runs");
    if (mv.step() == SQLITE_ROW) s->version_ = sqlite3_column_int64(mv.s, 0);
  }
  if (!init(s->db_, path, kRequestIdIndex)) return nullptr;
  // Issue 22: claims pick the oldest unfinished run by seq; idle polls read only those rows.
  if (!init(s->db_, path, "CREATE INDEX IF NOT EXISTS runs_unfinished ON runs(seq) WHERE state IN (1, 2)")) return nullptr;
  if (!open_conn(tpath, s->tdb_, true, "a write") || !init(s->tdb_, tpath, pragmas + kTrajectorySchema)) return nullptr;
  // Stores made before the split keep their trajectories in capture.db: copy
  // them over, then drop the old table. Two commits, each safe to repeat.
  if (old_chunks) {
    if (!init(s->db_, path, "ATTACH DATABASE '" + quoted + "' AS traj; "
                            "INSERT OR REPLACE INTO traj.chunks SELECT run_id, idx, csv FROM main.chunks; "
                            "DETACH DATABASE traj; DROP TABLE main.chunks;"))
      return nullptr;
  }
  // Reads on their own connections (WAL: readers never wait for the writer).
  if (!open_conn(path, s->rdb_, false, "a read") || !open_conn(tpath, s->trdb_, false, "a read")) return nullptr;
  sqlite3_exec(s->rdb_, "PRAGMA query_only=ON", nullptr, nullptr, nullptr);
  sqlite3_exec(s->trdb_, "PRAGMA query_only=ON", nullptr, nullptr, nullptr);
  // Checkpoints leave the commit path: the hooks replace SQLite's automatic
  // checkpoint (which would run, with its fsyncs, inside some commit) by a
  // wake-up of a thread that checkpoints both files on its own connection.
  if (!open_conn(path, s->cdb_, false, "a checkpoint")) return nullptr;
  if (!init(s->cdb_, path, "ATTACH DATABASE '" + quoted + "' AS traj")) return nullptr;
  sqlite3_wal_hook(s->db_, &SqliteStore::on_wal_commit, s.get());
  sqlite3_wal_hook(s->tdb_, &SqliteStore::on_wal_commit, s.get());
  s->checkpointer_ = std::thread([p = s.get()] {
    pthread_setname_np(pthread_self(), "store-checkpt");
    p->checkpoint_loop();
  });
  s->writer_ = std::thread([p = s.get()] {
    pthread_setname_np(pthread_self(), "store-writer");
    p->writer_loop();
  });
  return s;
}

SqliteStore::~SqliteStore() {
  if (writer_.joinable()) {
    {
      std::lock_guard lk(wmu_);
      wstop_ = true;  // what is queued is still written
    }
    wcv_.notify_all();
    writer_.join();
  }
  if (checkpointer_.joinable()) {
    {
      std::lock_guard lk(cmu_);
      cstop_ = true;
    }
    ccv_.notify_one();
    checkpointer_.join();
  }
  // The last connection to each file checkpoints it and removes its WAL.
  for (sqlite3* c : {cdb_, trdb_, rdb_, tdb_, db_})
    if (c) sqlite3_close(c);
}

int SqliteStore::on_wal_commit(void* self, sqlite3* db, const char*, int pages) {
  auto* s = static_cast<SqliteStore*>(self);
  const bool runs = db == s->db_;
  if (pages >= (runs ? kRunsCheckpointPages : kTrajectoryCheckpointPages)) {
    {
      std::lock_guard lk(s->cmu_);
      (runs ? s->runs_due_ : s->traj_due_) = true;
    }
    s->ccv_.notify_one();
  }
  return SQLITE_OK;
}

void SqliteStore::checkpoint_loop() {
  std::unique_lock lk(cmu_);
  for (;;) {
    // Woken by a large WAL (the hook); closing the store folds in the rest.
    ccv_.wait(lk, [&] { return cstop_ || runs_due_ || traj_due_; });
    if (cstop_) return;
    const bool runs = std::exchange(runs_due_, false), traj = std::exchange(traj_due_, false);
    lk.unlock();
    // PASSIVE: copies what it can without waiting for (or blocking) the writer or readers.
    for (auto [due, name] : {std::pair{runs, "main"}, std::pair{traj, "traj"}}) {
      int log = 0, done = 0;
      if (due && sqlite3_wal_checkpoint_v2(cdb_, name, SQLITE_CHECKPOINT_PASSIVE, &log, &done) == SQLITE_OK && done > 0)
        ++checkpoints_;
    }
    lk.lock();
  }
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

struct SqliteStore::Write {
  std::function<bool(sqlite3*)> op;  ///< one statement's work; false: it failed (sqlite3_errmsg says why)
  std::string error;
  int code = 0;
  bool ok = false;
  bool done = false;
};

bool SqliteStore::write(std::function<bool(sqlite3*)> op, Lead lead, std::string* error, int* code) {
  Write w;
  w.op = std::move(op);
  std::unique_lock q(wmu_);
  if (wstop_) {
    w.error = "the store is closed";
    w.code = SQLITE_MISUSE;
  } else {
    pending_.push_back(&w);
    // Leader/follower: an API thread that finds no commit in progress commits
    // the whole queue itself (no thread hop); one that finds one waits for it
    // and is usually carried in the next batch. Simulation workers hand
    // their writes to the writer thread, so a preempted low-priority worker
    // never holds a batch that submissions wait on.
    while (!w.done) {
      if (lead == Lead::kInline && !committing_) {
        lead_batch(q);
      } else {
        if (!committing_) wcv_.notify_one();
        done_cv_.wait(q);
      }
    }
  }
  if (error) *error = w.error;
  if (code) *code = w.code;
  set_code(w.ok ? kStoreOk : w.code);
  return w.ok;
}

void SqliteStore::lead_batch(std::unique_lock<std::mutex>& q) {
  committing_ = true;
  std::vector<Write*> batch;
  batch.swap(pending_);
  q.unlock();
  commit_batch(batch);
  q.lock();
  for (Write* w : batch) w->done = true;
  committing_ = false;
  done_cv_.notify_all();
  // What came meanwhile, if no waiter leads it; and a closing store's writer
  // thread, which waits for this batch before it ends.
  if (!pending_.empty() || wstop_) wcv_.notify_one();
}

void SqliteStore::writer_loop() {
  std::unique_lock q(wmu_);
  for (;;) {
    wcv_.wait(q, [&] { return (wstop_ || !pending_.empty()) && !committing_; });
    if (pending_.empty()) return;  // stopped, nothing left
    lead_batch(q);
  }
}

void SqliteStore::commit_batch(const std::vector<Write*>& batch) {
  max_batch_ = std::max(max_batch_.load(), static_cast<long>(batch.size()));
  if (commit_delay_.count() > 0) std::this_thread::sleep_for(commit_delay_);
  auto fail = [&](Write* w, const std::string& why, int code) {
    w->ok = false;
    w->error = why;
    w->code = code;
    set_error(why);
  };
  // Why the last statement failed. A statement that matched no row (an
  // UPDATE guarded by the run's state) fails without an SQLite error.
  auto why_failed = [&]() -> std::pair<std::string, int> {
    const int code = sqlite3_errcode(db_) & 0xff;
    if (code == SQLITE_OK || code == SQLITE_DONE || code == SQLITE_ROW)
      return {"the run is not in the state this change needs", SQLITE_CONSTRAINT};
    return {sqlite3_errmsg(db_), code};
  };
  std::string err;
  // One write: autocommit. Several: one transaction, a savepoint each, so a
  // bad one (a duplicate request_id) fails alone and the rest commit.
  const bool many = batch.size() > 1;
  if (!many) {
    if (batch[0]->op(db_)) batch[0]->ok = true;
    else {
      auto [why, code] = why_failed();
      fail(batch[0], why, code);
    }
    return;
  }
  if (!exec_on(db_, "BEGIN IMMEDIATE", err)) {
    const int code = sqlite3_extended_errcode(db_) & 0xff;
    for (Write* w : batch) fail(w, err, code);
    return;
  }
  for (std::size_t i = 0; i < batch.size(); ++i) {
    Write* w = batch[i];
    exec_on(db_, "SAVEPOINT one", err);
    if (w->op(db_)) {
      w->ok = true;
      exec_on(db_, "RELEASE one", err);
      continue;
    }
    auto [why, code] = why_failed();
    fail(w, why, code);
    // SQLITE_FULL, IOERR, NOMEM or BUSY inside a statement may roll back the
    // whole transaction, not only the statement: then nothing of this batch
    // is stored, and every write in it is told so.
    if (sqlite3_get_autocommit(db_)) {
      for (Write* o : batch)
        if (o != w) fail(o, "rolled back with the rest of its batch: " + why, code);
      return;
    }
    exec_on(db_, "ROLLBACK TO one", err);
    exec_on(db_, "RELEASE one", err);
  }
  // COMMIT can fail too (a full disk shows there in WAL mode): never leave the
  // writer inside a transaction, or later "committed" writes would not be.
  if (exec_on(db_, "COMMIT", err)) return;
  const int code = sqlite3_extended_errcode(db_) & 0xff;
  if (!sqlite3_get_autocommit(db_)) {
    std::string ignored;
    exec_on(db_, "ROLLBACK", ignored);
  }
  for (Write* w : batch)
    if (w->ok) fail(w, err, code);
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
      if (st.step() != SQLITE_ROW) return idx > 0;
      chunk = col_text(st.s, 0);
    }
    if (!f(chunk)) return true;
  }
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

bool SqliteStore::integrity_check(std::string& detail) {
  detail.clear();
  // On the read connections: the writers go on meanwhile.
  for (auto [db, m] : {std::pair{rdb_, &rmu_}, std::pair{trdb_, &trmu_}}) {
    std::lock_guard lk(*m);
    Stmt st(db, "PRAGMA integrity_check");
    std::string d;
    while (st.step() == SQLITE_ROW) d += col_text(st.s, 0);
    if (d != "ok") detail += (detail.empty() ? "" : "; ") + std::string(sqlite3_db_filename(db, "main")) + ": " + d;
  }
  if (detail.empty()) detail = "ok";
  return detail == "ok";
}

void SqliteStore::set_error(const std::string& why) {
  std::lock_guard lk(emu_);
  last_error_ = why;
}

// Issue 22: leases. One process: the writer thread orders the runs-file
// writes; fence_mu_ orders each lease check with the chunk write it guards,
// and a claim's or re-queue's removal of the partial trajectory.

bool SqliteStore::holds(const Lease& lease) {
  std::lock_guard lk(rmu_);
  Stmt st(rdb_, "SELECT 1 FROM runs WHERE id = ? AND epoch = ? AND state = 2");
  st.text(1, lease.run_id).i64(2, lease.epoch);
  return st.step() == SQLITE_ROW;
}

Store::Result SqliteStore::claim_locked(const std::string& id, const std::string& replica, std::chrono::milliseconds ttl,
                                        std::optional<Claim>& out) {
  out.reset();
  std::string taken;
  const std::int64_t now = wall_ns();
  const std::int64_t until = now + std::chrono::duration_cast<std::chrono::nanoseconds>(ttl).count();
  const bool ok = write([&](sqlite3* db) {
    taken.clear();
    {
      // The oldest unfinished run by seq, QUEUED or RUNNING with an expired
      // lease (0: a store from before leases, or a crash: expired), so a dead
      // holder's runs do not wait behind the queue (index runs_unfinished).
      Stmt pick(db, id.empty() ? "SELECT id FROM runs WHERE state IN (1, 2) AND (state = 1 OR lease_expiry_ns <= ?2) "
                                 "ORDER BY seq LIMIT 1"
                               : "SELECT id FROM runs WHERE id = ?1 AND (state = 1 OR (state = 2 AND lease_expiry_ns <= ?2))");
      if (!id.empty()) pick.text(1, id);
      pick.i64(2, now);
      if (pick.step() == SQLITE_ROW) taken = col_text(pick.s, 0);
    }
    if (taken.empty()) return true;  // nothing to take: committed as a no-op
    Stmt up(db, "UPDATE runs SET state = 2, attempts = attempts + 1, epoch = epoch + 1, lease_owner = ?, "
                "lease_expiry_ns = ?, start_time_ns = ?, version = ? WHERE id = ?");
    up.text(1, replica).i64(2, until).i64(3, now).i64(4, next_version()).text(5, taken);
    return up.done() && sqlite3_changes(db) == 1;
  }, Lead::kWriterThread);
  if (!ok) return Result::kError;
  if (taken.empty()) return Result::kOk;
  if (!delete_chunks(taken)) return Result::kError;  // a partial trajectory of an earlier attempt
  auto r = get(taken);
  if (!r) return Result::kError;
  Claim c;
  c.lease = Lease{taken, r->epoch, r->attempts, replica, r->lease_expiry_ns};
  c.run = std::move(*r);
  out = std::move(c);
  return Result::kOk;
}

Store::Result SqliteStore::claim(const std::string& replica, std::chrono::milliseconds ttl, std::optional<Claim>& out) {
  std::lock_guard fk(fence_mu_);
  return claim_locked("", replica, ttl, out);
}

Store::Result SqliteStore::claim_run(const std::string& id, const std::string& replica, std::chrono::milliseconds ttl,
                                     std::optional<Claim>& out) {
  std::lock_guard fk(fence_mu_);
  return claim_locked(id, replica, ttl, out);
}

Store::Result SqliteStore::renew(Lease& lease, std::chrono::milliseconds ttl, bool* cancel_requested) {
  const std::int64_t until = wall_ns() + std::chrono::duration_cast<std::chrono::nanoseconds>(ttl).count();
  bool held = false, cancel = false;
  const bool ok = write([&](sqlite3* db) {
    Stmt up(db, "UPDATE runs SET lease_expiry_ns = ? WHERE id = ? AND epoch = ? AND state = 2");
    up.i64(1, until).text(2, lease.run_id).i64(3, lease.epoch);
    if (!up.done()) return false;
    held = sqlite3_changes(db) == 1;
    if (held) {
      Stmt c(db, "SELECT cancel_requested FROM runs WHERE id = ?");
      c.text(1, lease.run_id);
      cancel = c.step() == SQLITE_ROW && sqlite3_column_int(c.s, 0) != 0;
    }
    return true;
  }, Lead::kWriterThread);
  if (!ok) return Result::kError;
  if (!held) {
    set_code(kStoreFenced);
    return Result::kFenced;
  }
  lease.expiry_ns = until;
  if (cancel_requested) *cancel_requested = cancel;
  return Result::kOk;
}

Store::Result SqliteStore::append_chunk(const Lease& lease, int index, const std::string& csv, bool durable) {
  std::lock_guard fk(fence_mu_);
  if (!holds(lease)) {
    set_code(kStoreFenced);
    return Result::kFenced;
  }
  return append_chunk(lease.run_id, index, csv, durable) ? Result::kOk : Result::kError;
}

Store::Result SqliteStore::finish(const Lease& lease, RunStateCode state, std::int64_t end_ns, const std::string& summary,
                                  const std::string& failure, double sim_time, int last_index,
                                  const std::string& last_chunk) {
  std::lock_guard fk(fence_mu_);
  if (!holds(lease)) {
    set_code(kStoreFenced);
    return Result::kFenced;
  }
  if (!last_chunk.empty() && !append_chunk(lease.run_id, last_index, last_chunk, /*durable=*/true)) return Result::kError;
  bool changed = false;
  const bool ok = write([&](sqlite3* db) {
    Stmt st(db, "UPDATE runs SET state = ?, end_time_ns = ?, summary = ?, failure = ?, sim_time = ?, lease_owner = '', "
                "lease_expiry_ns = 0, version = ? WHERE id = ? AND epoch = ? AND state = 2");
    st.i64(1, static_cast<int>(state)).i64(2, end_ns).blob(3, summary).text(4, failure).real(5, sim_time);
    st.i64(6, next_version()).text(7, lease.run_id).i64(8, lease.epoch);
    if (!st.done()) return false;
    changed = sqlite3_changes(db) == 1;
    return true;
  }, Lead::kWriterThread);
  if (!ok) return Result::kError;
  if (!changed) {
    set_code(kStoreFenced);
    return Result::kFenced;
  }
  return Result::kOk;
}

Store::Result SqliteStore::requeue(const Lease& lease) {
  std::lock_guard fk(fence_mu_);
  bool changed = false;
  const bool ok = write([&](sqlite3* db) {
    Stmt up(db, "UPDATE runs SET state = 1, lease_owner = '', lease_expiry_ns = 0, version = ? "
                "WHERE id = ? AND epoch = ? AND state = 2");
    up.i64(1, next_version()).text(2, lease.run_id).i64(3, lease.epoch);
    if (!up.done()) return false;
    changed = sqlite3_changes(db) == 1;
    return true;
  }, Lead::kWriterThread);
  if (!ok) return Result::kError;
  if (!changed) {
    set_code(kStoreFenced);
    return Result::kFenced;
  }
  return delete_chunks(lease.run_id) ? Result::kOk : Result::kError;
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

bool SqliteStore::ping(std::string& detail) {
  detail = "ok";
  return true;
}

}  // namespace capture::server
