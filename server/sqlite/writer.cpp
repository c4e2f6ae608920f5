// The SQLite store's writes: group commit of the runs file (a leader commits
// the queue of writes in one transaction, a savepoint each) and the
// checkpoints that run beside it on a thread of their own.
#include "server/store_sqlite.h"

#include <algorithm>
#include <utility>

#include "server/sqlite/sql.h"

namespace capture::server {

using namespace sqlite;

namespace {

/// WAL sizes [pages of 4 KiB] past which the checkpointer folds a file's WAL
/// back. The first commit after a checkpoint restarts the WAL and fsyncs its
/// header, inside that commit: capture.db is checkpointed seldom (every 64
/// MiB, ~16 s at 100 submissions/s), so few submissions pay it;
/// trajectories.db, written in large chunks by the workers only, at
/// SQLite's default.
constexpr int kRunsCheckpointPages = 16384;
constexpr int kTrajectoryCheckpointPages = 1000;

}  // namespace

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

void SqliteStore::set_error(const std::string& why) {
  std::lock_guard lk(emu_);
  last_error_ = why;
}

}  // namespace capture::server
