// The durable run store: SQLite in WAL mode in the data dir.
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
#pragma once

#include <sqlite3.h>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace capture::server {

enum class RunStateCode : int { kQueued = 1, kRunning = 2, kDone = 3, kFailed = 4, kCancelled = 5 };

struct RunRecord {
  std::string id;
  std::int64_t seq = 0;            ///< submission order
  std::string request_id;
  RunStateCode state = RunStateCode::kQueued;
  std::string scenario;            ///< serialized capture.v1.Scenario
  std::string scenario_name;
  std::int64_t create_time_ns = 0, start_time_ns = 0, end_time_ns = 0;  ///< Unix epoch
  std::string failure;
  std::string summary;             ///< serialized capture.v1.RunSummary ("" until the end)
  int attempts = 0;
  double sim_time = 0.0;           ///< [s] at the end
  std::string owner;               ///< the token name that submitted it ("local" without tokens)
  std::string robot_kind = "planar";  ///< issue 17: "planar" or "urdf" (a spatial run); stores before: "planar"
  int joint_count = 0;             ///< issue 17: moving joints n (0 in stores made before issue 17)
  std::string sweep_id;            ///< issue 19: the sweep it is a sample of ("" alone; stores before: "")
  std::int64_t sweep_point = 0;    ///< issue 19: its point index k in that sweep
  int sweep_solver = 0;            ///< issue 19: its solver index j (Sweep.solvers; 0 when that is empty)
};

/// Issue 19: a campaign (capture.v1.SweepRun), its samples being runs with sweep_id.
struct SweepRecord {
  std::string id;
  std::int64_t seq = 0;          ///< submission order
  std::string request_id;
  std::string owner;             ///< the token name that submitted it
  RunStateCode state = RunStateCode::kQueued;  ///< stored: kQueued while open, then kDone or kCancelled
  std::string sweep;             ///< serialized capture.v1.Sweep, prepared (base inline)
  std::string name;              ///< the base scenario's name
  std::int64_t points = 0;       ///< points of the sweep
  std::int64_t samples = 0;      ///< its runs: points x solvers
  std::int64_t create_time_ns = 0, end_time_ns = 0;
  bool cancel_requested = false;
  std::string statistics;        ///< serialized capture.v1.SweepStatistics ("" until it ends)
};

/// What the statistics of a sweep need of one sample.
struct SweepSampleRecord {
  std::string run_id;
  std::int64_t point = 0;
  int solver = 0;
  RunStateCode state = RunStateCode::kQueued;
  std::string summary;  ///< serialized capture.v1.RunSummary ("" if it never ran)
  std::string failure;
};

class Store {
 public:
  enum class Sync { kNormal, kFull };
  /// Opens (creating) data_dir/capture.db. nullptr with `error` on failure.
  static std::unique_ptr<Store> open(const std::string& data_dir, Sync sync, std::string& error);
  ~Store();

  /// Inserts a new run, durably (committed when this returns true). Callers
  /// on several threads are committed together (group commit). On failure,
  /// `error` says why and `code` is SQLite's primary result code
  /// (SQLITE_FULL, SQLITE_READONLY, SQLITE_CONSTRAINT, ...).
  bool insert(RunRecord& r, std::string& error, int& code);
  std::optional<RunRecord> get(const std::string& id);
  /// The run `owner` submitted with `request_id` (idempotency keys are per owner).
  std::optional<RunRecord> find_by_request_id(const std::string& owner, const std::string& request_id);
  /// Bytes free for this process in the data dir's file system; -1 if unknown.
  double free_bytes() const;
  /// Newest first, seq < before_seq (0: from the newest), optional state filter (0: all).
  std::vector<RunRecord> list(int state, std::int64_t before_seq, int limit);
  /// QUEUED and RUNNING runs, oldest first (crash recovery).
  std::vector<RunRecord> unfinished();

  bool mark_running(const std::string& id, std::int64_t start_ns, int attempts);
  /// Back to QUEUED with its partial trajectory removed (checkpoint for re-run);
  /// false, and nothing changed, for a run that has ended.
  bool requeue(const std::string& id);
  /// `durable`: fsync it now even under Sync::kNormal (a run's last chunk).
  bool append_chunk(const std::string& id, int index, const std::string& csv, bool durable = false);
  /// The last chunk (committed and fsynced first, in trajectories.db), then
  /// the final state and summary: an ended run always has its whole trajectory.
  bool finish(const std::string& id, RunStateCode state, std::int64_t end_ns, const std::string& summary,
              const std::string& failure, double sim_time, int last_index, const std::string& last_chunk);
  /// Cancels a run that has not started; false if it is not QUEUED.
  bool cancel_queued(const std::string& id, std::int64_t end_ns);
  /// Calls `f` with each trajectory chunk in order; false if the run has none.
  bool read_chunks(const std::string& id, const std::function<bool(const std::string&)>& f);
  // Issue 19: sweeps.
  /// The sweep and all its sample runs in one transaction: all stored or none.
  bool insert_sweep(SweepRecord& s, std::vector<RunRecord>& runs, std::string& error, int& code);
  std::optional<SweepRecord> get_sweep(const std::string& id);
  std::optional<SweepRecord> find_sweep_by_request_id(const std::string& owner, const std::string& request_id);
  /// Newest first, seq < before_seq (0: from the newest).
  std::vector<SweepRecord> list_sweeps(std::int64_t before_seq, int limit);
  /// Sweeps not yet ended, oldest first (recovery).
  std::vector<SweepRecord> unfinished_sweeps();
  /// The samples of a sweep, by point index.
  std::vector<SweepSampleRecord> sweep_samples(const std::string& sweep_id);
  /// The sweep's samples by state (index: RunStateCode).
  std::array<std::int64_t, 6> sweep_counts(const std::string& sweep_id);
  /// Newest first, seq < before_seq: the runs of one sweep (ListRuns with a sweep filter).
  std::vector<RunRecord> list_sweep_runs(const std::string& sweep_id, int state, std::int64_t before_seq, int limit);
  /// Marks the sweep's cancellation (kept across a restart); false if it has ended.
  bool request_sweep_cancel(const std::string& id);
  /// Cancels those of `ids` still QUEUED, in one transaction; the ones it changed in `cancelled`.
  bool cancel_queued_many(const std::vector<std::string>& ids, std::int64_t end_ns, std::vector<std::string>& cancelled);
  /// The end of a sweep (once: false if it had already ended).
  bool finish_sweep(const std::string& id, RunStateCode state, std::int64_t end_ns, const std::string& statistics);

  /// PRAGMA integrity_check == "ok".
  bool integrity_check(std::string& detail);

  std::string last_error() {
    std::lock_guard lk(emu_);
    return last_error_;
  }
  /// Checkpoints that copied frames back (background checkpointer; for tests).
  long checkpoints() const { return checkpoints_.load(); }
  /// The largest batch committed so far (group commit; for tests).
  long max_batch() const { return max_batch_.load(); }
  /// Test hook: every batch waits this long before it commits, so that
  /// concurrent writers pile up behind it.
  void set_commit_delay_for_test(std::chrono::microseconds d) { commit_delay_ = d; }

 private:
  struct Write;
  Store() = default;
  RunRecord row(sqlite3_stmt* st);
  SweepRecord sweep_row(sqlite3_stmt* st);
  /// The sweeps matching `where` (SQL after WHERE, with ? placeholders that `bind` fills).
  template <class Bind>
  std::vector<SweepRecord> sweeps_where(const std::string& where, Bind bind);
  /// The data dir is mounted read-only: `error`, `code` (SQLITE_READONLY) set.
  bool read_only(std::string& error, int& code);
  std::optional<SweepRecord> get_sweep_where(const char* unique_key, const std::vector<std::string>& values);
  /// The run whose `unique_key` (constant SQL with ? placeholders: "id = ?",
  /// "owner = ? AND request_id = ?") matches `values`.
  std::optional<RunRecord> get_where(const char* unique_key, const std::vector<std::string>& values);
  /// Who may commit a batch: the calling (API) thread itself, or only the writer thread.
  enum class Lead { kInline, kWriterThread };
  /// Runs `op` in a group commit; true once committed.
  bool write(std::function<bool(sqlite3*)> op, Lead lead, std::string* error = nullptr, int* code = nullptr);
  /// Commits everything queued (wmu_ held on entry and on return).
  void lead_batch(std::unique_lock<std::mutex>& q);
  void writer_loop();
  void commit_batch(const std::vector<Write*>& batch);
  void checkpoint_loop();
  static int on_wal_commit(void* self, sqlite3* db, const char* name, int pages);

  void set_error(const std::string& why);

  // capture.db holds the runs, trajectories.db their trajectory chunks.
  sqlite3* db_ = nullptr;    ///< runs: the writer (its thread's alone)
  sqlite3* rdb_ = nullptr;   ///< runs: reads (rmu_; WAL: never blocked by the writer)
  sqlite3* tdb_ = nullptr;   ///< trajectories: the writer (tmu_)
  sqlite3* trdb_ = nullptr;  ///< trajectories: reads (trmu_)
  sqlite3* cdb_ = nullptr;   ///< the checkpointer's (both files attached)
  std::mutex rmu_, tmu_, trmu_, emu_;
  std::string last_error_;  ///< emu_
  std::string dir_;
  Sync sync_ = Sync::kNormal;

  // The writer thread and its queue (group commit).
  std::mutex wmu_;
  std::condition_variable wcv_, done_cv_;
  std::vector<Write*> pending_;
  bool committing_ = false;  ///< a batch is being committed (by an API thread or the writer)
  std::atomic<long> max_batch_{0};
  std::chrono::microseconds commit_delay_{0};
  bool wstop_ = false;
  std::thread writer_;

  // Background checkpoints, woken by the WAL hook.
  std::mutex cmu_;
  std::condition_variable ccv_;
  bool cstop_ = false;
  bool runs_due_ = false, traj_due_ = false;  ///< a file's WAL is past its checkpoint size
  std::atomic<long> checkpoints_{0};
  std::thread checkpointer_;
};

const char* to_string(RunStateCode s);
bool is_terminal(RunStateCode s);

}  // namespace capture::server
