// The SQLite store (the default backend): see server/store.h for the
// interface and its meaning. Its code is server/sqlite/: schema.cpp (the
// files, the schema and its migrations), writer.cpp (group commit and
// checkpoints), runs.cpp, sweeps.cpp and leases.cpp.
//
// Two SQLite files in the data dir: capture.db (the runs) and
// trajectories.db (their trajectory chunks), so a trajectory's large writes
// never hold the write lock a submission needs.
//
// Durability: journal_mode=WAL with synchronous=NORMAL by default. A commit
// is in the WAL file before it returns, so a crashed process (kill -9) loses
// nothing acknowledged; on power loss the last transactions before the crash
// may roll back (the WAL is fsynced at checkpoints only). `--sync full`
// fsyncs every commit and survives power loss, at a cost per submit
// (docs/service.md).
//
// Latency: writes to capture.db are group-committed: concurrent submissions
// share one transaction, one WAL append and, with --sync full, one fsync.
// An API thread that finds no commit in progress commits the queue itself;
// the simulation workers' writes go through a writer thread at the API
// threads' priority, so a preempted low-priority worker never holds a batch.
// WAL checkpoints run on a thread and connection of their own (PASSIVE: they
// never block a writer), so no commit waits for their fsyncs.
//
// Leases: one process, so the lease columns (epoch, lease_owner,
// lease_expiry_ns by the system clock) are checked by the single writer;
// fence_mu_ orders a claim's or re-queue's removal of a partial trajectory
// with fenced chunk writes (the chunks live in the other file). Schema
// version in PRAGMA user_version (1: the lease columns), migrated at open.
#pragma once

#include <sqlite3.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "server/store.h"

namespace capture::server {
namespace sqlite {
struct Stmt;
}  // namespace sqlite

class SqliteStore final : public Store {
 public:
  /// Opens (creating) data_dir/capture.db. nullptr with `error` on failure.
  static std::unique_ptr<SqliteStore> open(const std::string& data_dir, Sync sync, std::string& error);
  ~SqliteStore() override;

  const char* backend() const override { return "sqlite"; }
  bool insert(RunRecord& r, std::string& error, int& code) override;
  std::optional<RunRecord> get(const std::string& id) override;
  std::optional<RunRecord> find_by_request_id(const std::string& owner, const std::string& request_id) override;
  double free_bytes() const override;
  std::vector<RunRecord> list(int state, std::int64_t before_seq, int limit) override;
  std::int64_t count_runs(RunStateCode state) override;
  std::vector<RunRecord> unfinished() override;

  bool mark_running(const std::string& id, std::int64_t start_ns, int attempts) override;
  bool requeue(const std::string& id) override;
  bool append_chunk(const std::string& id, int index, const std::string& csv, bool durable = false) override;
  bool finish(const std::string& id, RunStateCode state, std::int64_t end_ns, const std::string& summary,
              const std::string& failure, double sim_time, int last_index, const std::string& last_chunk) override;
  bool cancel_queued(const std::string& id, std::int64_t end_ns) override;
  bool read_chunks(const std::string& id, const std::function<bool(const std::string&)>& f) override;

  Result claim(const std::string& replica, std::chrono::milliseconds ttl, std::optional<Claim>& out) override;
  Result claim_run(const std::string& id, const std::string& replica, std::chrono::milliseconds ttl,
                   std::optional<Claim>& out) override;
  Result renew(Lease& lease, std::chrono::milliseconds ttl, bool* cancel_requested = nullptr) override;
  Result append_chunk(const Lease& lease, int index, const std::string& csv, bool durable = false) override;
  Result finish(const Lease& lease, RunStateCode state, std::int64_t end_ns, const std::string& summary,
                const std::string& failure, double sim_time, int last_index, const std::string& last_chunk) override;
  Result requeue(const Lease& lease) override;
  bool request_cancel(const std::string& id) override;
  std::vector<RunRecord> changes_since(std::int64_t cursor, int limit) override;
  bool ping(std::string& detail) override;

  bool insert_sweep(SweepRecord& s, std::vector<RunRecord>& runs, std::string& error, int& code) override;
  std::optional<SweepRecord> get_sweep(const std::string& id) override;
  std::optional<SweepRecord> find_sweep_by_request_id(const std::string& owner, const std::string& request_id) override;
  std::vector<SweepRecord> list_sweeps(std::int64_t before_seq, int limit) override;
  std::vector<SweepRecord> unfinished_sweeps() override;
  std::vector<SweepSampleRecord> sweep_samples(const std::string& sweep_id) override;
  std::array<std::int64_t, 6> sweep_counts(const std::string& sweep_id) override;
  std::vector<RunRecord> list_sweep_runs(const std::string& sweep_id, int state, std::int64_t before_seq,
                                         int limit) override;
  bool request_sweep_cancel(const std::string& id) override;
  bool cancel_queued_many(const std::vector<std::string>& ids, std::int64_t end_ns,
                          std::vector<std::string>& cancelled) override;
  bool finish_sweep(const std::string& id, RunStateCode state, std::int64_t end_ns,
                    const std::string& statistics) override;

  bool integrity_check(std::string& detail) override;

  std::string last_error() override {
    std::lock_guard lk(emu_);
    return last_error_;
  }
  long checkpoints() const override { return checkpoints_.load(); }
  long max_batch() const override { return max_batch_.load(); }
  void set_commit_delay_for_test(std::chrono::microseconds d) override { commit_delay_ = d; }

 private:
  struct Write;
  SqliteStore() = default;
  RunRecord row(sqlite3_stmt* st);
  SweepRecord sweep_row(sqlite3_stmt* st);
  template <class Bind>
  std::vector<SweepRecord> sweeps_where(const std::string& where, Bind bind);
  bool read_only(std::string& error, int& code);
  std::optional<SweepRecord> get_sweep_where(const char* unique_key, const std::vector<std::string>& values);
  std::optional<RunRecord> get_where(const char* unique_key, const std::vector<std::string>& values);
  enum class Lead { kInline, kWriterThread };
  bool write(std::function<bool(sqlite3*)> op, Lead lead, std::string* error = nullptr, int* code = nullptr);
  void lead_batch(std::unique_lock<std::mutex>& q);
  void writer_loop();
  void commit_batch(const std::vector<Write*>& batch);
  void checkpoint_loop();
  static int on_wal_commit(void* self, sqlite3* db, const char* name, int pages);
  /// The claim of `id` ("" : the oldest claimable); fence_mu_ held.
  Result claim_locked(const std::string& id, const std::string& replica, std::chrono::milliseconds ttl,
                      std::optional<Claim>& out);
  /// The run is RUNNING at the lease's epoch (read connection).
  bool holds(const Lease& lease);
  bool delete_chunks(const std::string& id);
  /// A write fenced by a lease, run by the writer thread: `sql` (its
  /// parameters bound by `bind`) must change one row, else the lease is lost
  /// (kFenced); kError if it failed.
  Result fenced_update(const char* sql, const std::function<void(sqlite::Stmt&)>& bind);
  std::int64_t next_version() { return ++version_; }

  void set_error(const std::string& why);

  sqlite3* db_ = nullptr;    ///< runs: the writer (its thread's alone)
  sqlite3* rdb_ = nullptr;   ///< runs: reads (rmu_; WAL: never blocked by the writer)
  sqlite3* tdb_ = nullptr;   ///< trajectories: the writer (tmu_)
  sqlite3* trdb_ = nullptr;  ///< trajectories: reads (trmu_)
  sqlite3* cdb_ = nullptr;   ///< the checkpointer's (both files attached)
  std::mutex rmu_, tmu_, trmu_, emu_;
  std::mutex fence_mu_;      ///< a lease check and the chunk write it guards
  std::atomic<std::int64_t> version_{0};  ///< the last version handed out
  std::string last_error_;  ///< emu_
  std::string dir_;
  Sync sync_ = Sync::kNormal;

  std::mutex wmu_;
  std::condition_variable wcv_, done_cv_;
  std::vector<Write*> pending_;
  bool committing_ = false;
  std::atomic<long> max_batch_{0};
  std::chrono::microseconds commit_delay_{0};
  bool wstop_ = false;
  std::thread writer_;

  std::mutex cmu_;
  std::condition_variable ccv_;
  bool cstop_ = false;
  bool runs_due_ = false, traj_due_ = false;
  std::atomic<long> checkpoints_{0};
  std::thread checkpointer_;
};

}  // namespace capture::server
