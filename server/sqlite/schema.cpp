// The SQLite store's files and schema: open() creates or migrates
// capture.db (runs, sweeps) and trajectories.db (their chunks), and starts
// the writer and checkpointer threads; the destructor stops them.
#include "server/store_sqlite.h"

#include <pthread.h>

#include <algorithm>
#include <filesystem>

#include "server/sqlite/sql.h"

namespace capture::server {

using namespace sqlite;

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

/// A sweep's samples by point (after the migration that adds the columns).
constexpr const char* kSweepIndex =
    "CREATE INDEX IF NOT EXISTS runs_sweep ON runs(sweep_id, sweep_point) WHERE sweep_id != ''";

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

/// Schema version 1 (PRAGMA user_version): leases, fencing epochs and the change counter.
constexpr int kSchemaVersion = 1;
constexpr const char* kLeaseColumns[][2] = {
    {"epoch", "ALTER TABLE runs ADD COLUMN epoch INTEGER NOT NULL DEFAULT 0"},
    {"lease_owner", "ALTER TABLE runs ADD COLUMN lease_owner TEXT NOT NULL DEFAULT ''"},
    {"lease_expiry_ns", "ALTER TABLE runs ADD COLUMN lease_expiry_ns INTEGER NOT NULL DEFAULT 0"},
    {"version", "ALTER TABLE runs ADD COLUMN version INTEGER NOT NULL DEFAULT 0"},
    {"cancel_requested", "ALTER TABLE runs ADD COLUMN cancel_requested INTEGER NOT NULL DEFAULT 0"},
};
constexpr const char* kVersionIndex = "CREATE INDEX IF NOT EXISTS runs_version ON runs(version)";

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
  // The robot of each run (stores made before held planar runs only).
  if (!has_robot && !init(s->db_, path,
                          "BEGIN; ALTER TABLE runs ADD COLUMN robot_kind TEXT NOT NULL DEFAULT 'planar'; "
                          "ALTER TABLE runs ADD COLUMN joint_count INTEGER NOT NULL DEFAULT 0; COMMIT;"))
    return nullptr;
  // Each run's sweep (stores made before held runs submitted alone).
  if (!has_sweep && !init(s->db_, path,
                          "BEGIN; ALTER TABLE runs ADD COLUMN sweep_id TEXT NOT NULL DEFAULT ''; "
                          "ALTER TABLE runs ADD COLUMN sweep_point INTEGER NOT NULL DEFAULT 0; "
                          "ALTER TABLE runs ADD COLUMN sweep_solver INTEGER NOT NULL DEFAULT 0; COMMIT;"))
    return nullptr;
  if (!init(s->db_, path, kSweepIndex)) return nullptr;
  // Schema version 1 (leases). Each column is added only if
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
  // Claims pick the oldest unfinished run by seq; idle polls read only those rows.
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

}  // namespace capture::server
