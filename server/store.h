// The durable run store: one interface, two backends.
//
//  * SQLite (the default, server/store_sqlite.h): two files in the data dir,
//    WAL mode, group commit; one server process.
//  * PostgreSQL (server/store_postgres.h, `--store postgres://...`): one
//    database shared by several server replicas.
//
// Both implement the same meaning for every method below; the unit tests
// (tests/test_store_backends.cpp) run the same cases against both.
//
// Leases. A run is executed under a lease: `claim` takes a run
// (the oldest by submission that is QUEUED, or RUNNING with a lease that
// expired because its replica died), marks it RUNNING and bumps its `epoch`; the worker renews
// the lease (`renew`) well within its ttl, and every write it makes for the
// run (chunks, the end, a re-queue) carries the Lease. The store refuses a
// write whose epoch is not the stored one, or for a run no longer RUNNING
// (Result::kFenced): a run may be started twice (a replica that stalled past
// its ttl and one that took the run over), but exactly one completion is
// committed. Lease expiry is judged by the database's clock (PostgreSQL's
// clock_timestamp(); SQLite: this process's system clock), never a replica's.
//
// Changes of runs another replica executes: every change of a run's row
// (insert, claim, renew excluded, requeue, finish, cancel) sets its
// `version` to a new value of one store-wide increasing counter. A reader
// that watches one run polls get(id) and acts when `version` changed (no gap
// possible). `changes_since(cursor)` lists rows with version > cursor in
// version order; on PostgreSQL a version is taken when its transaction
// writes, so a transaction can commit a lower version after a reader saw a
// higher one: pollers that need every change re-read with an overlap
// (cursor - kChangesOverlap) and de-duplicate by (id, version).
//
// Errors. Methods that return bool/optional keep the calling thread's
// outcome in last_code() / last_error(); `int& code` outputs and last_code()
// use the values of SQLite's primary result codes (SQLITE_CONSTRAINT = 19,
// ...; PostgreSQL's SQLSTATEs are mapped onto them) plus kStoreUnavailable
// (the database cannot be reached: the next call reconnects) and
// kStoreFenced. Messages never contain a password (redact_uri).
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace capture::server {

enum class RunStateCode : int { kQueued = 1, kRunning = 2, kDone = 3, kFailed = 4, kCancelled = 5 };

/// Result codes (last_code(), `int& code`): SQLite's primary codes' values.
enum StoreCode : int {
  kStoreOk = 0,
  kStoreError = 1,         ///< SQLITE_ERROR: anything else (a bug, bad SQL, ...)
  kStoreBusy = 5,          ///< SQLITE_BUSY: a lock or statement timeout, a serialization failure: retry
  kStoreReadOnly = 8,      ///< SQLITE_READONLY (PostgreSQL: a read-only transaction / standby)
  kStoreIoErr = 10,        ///< SQLITE_IOERR
  kStoreFull = 13,         ///< SQLITE_FULL (PostgreSQL: disk_full, 53100)
  kStoreCantOpen = 14,     ///< SQLITE_CANTOPEN
  kStoreConstraint = 19,   ///< SQLITE_CONSTRAINT (PostgreSQL: class 23, e.g. unique_violation)
  kStoreMisuse = 21,       ///< SQLITE_MISUSE: the store is closed
  kStoreUnavailable = 1000,  ///< the database cannot be reached now (connection lost, shutting down, refused)
  kStoreFenced = 1001,       ///< a write under a stale lease (or for a run that is no longer RUNNING)
  kStoreInvalidData = 1002,  ///< the database refuses a value (PostgreSQL: class 22, e.g. a NUL in text): not retryable
};

struct RunRecord {
  std::string id;
  std::int64_t seq = 0;            ///< submission order
  std::string request_id;
  RunStateCode state = RunStateCode::kQueued;
  std::string scenario;            ///< serialized capture.v1.Scenario
  std::string scenario_name;
  /// Unix epoch. Replica mode: start_time_ns is the database's clock (the claim writes it);
  /// create_time_ns and end_time_ns are the clocks of the replicas that took and ended the run.
  std::int64_t create_time_ns = 0, start_time_ns = 0, end_time_ns = 0;
  std::string failure;
  std::string summary;             ///< serialized capture.v1.RunSummary ("" until the end)
  int attempts = 0;
  double sim_time = 0.0;           ///< [s] at the end
  std::string owner;               ///< the token name that submitted it ("local" without tokens)
  std::string robot_kind = "planar";  ///< "planar" or "urdf" (a spatial run); stores made before URDF robots: "planar"
  int joint_count = 0;             ///< moving joints n (0 in stores made before URDF robots)
  std::string sweep_id;            ///< the sweep it is a sample of ("" alone; stores made before sweeps: "")
  std::int64_t sweep_point = 0;    ///< its point index k in that sweep
  int sweep_solver = 0;            ///< its solver index j (Sweep.solvers; 0 when that is empty)
  // Leases and change tracking (read-only for callers; stores made before leases: 0 / "").
  std::int64_t epoch = 0;          ///< bumped by every claim
  std::string lease_owner;         ///< the replica holding the lease ("" when none)
  std::int64_t lease_expiry_ns = 0;  ///< Unix epoch, by the database's clock (0: none)
  std::int64_t version = 0;        ///< store-wide change counter at this row's last change
  bool cancel_requested = false;   ///< request_cancel() was called while it ran
};

/// A campaign (capture.v1.SweepRun), its samples being runs with sweep_id.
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

/// The right to write one run's execution (see the top of this file).
struct Lease {
  std::string run_id;
  std::int64_t epoch = 0;   ///< the run's epoch when claimed: fenced writes compare it
  int attempt = 0;          ///< the run's attempts after the claim (1 on the first)
  std::string replica;      ///< who holds it
  std::int64_t expiry_ns = 0;  ///< Unix epoch, database clock, as of the claim or last renew
};

struct Claim {
  RunRecord run;  ///< as stored after the claim (RUNNING, attempts and epoch bumped)
  Lease lease;
};

class Store {
 public:
  enum class Sync { kNormal, kFull };
  /// Outcome of the lease API's calls.
  enum class Result {
    kOk,
    kFenced,       ///< refused: the epoch moved on, or the run is not RUNNING (ended, re-queued)
    kUnavailable,  ///< the database cannot be reached (nothing changed as far as this call knows): retry later
    kError,        ///< anything else (last_error() says what)
  };
  /// The SQLite store in data_dir (kept for the callers that knew one backend only; open_store chooses a backend).
  static std::unique_ptr<Store> open(const std::string& data_dir, Sync sync, std::string& error);
  virtual ~Store() = default;

  /// "sqlite" or "postgres".
  virtual const char* backend() const = 0;

  /// Inserts a new run, durably (committed when this returns true). Callers
  /// on several threads may be committed together (group commit). On failure,
  /// `error` says why and `code` is a StoreCode. A (owner, request_id) already
  /// stored fails with kStoreConstraint (the database's unique index decides,
  /// across replicas too); see insert_or_get for the idempotent form.
  virtual bool insert(RunRecord& r, std::string& error, int& code) = 0;
  /// Idempotent submission: inserts `r`, or, if its (owner, request_id) is
  /// already stored (even by a concurrent insert on another replica), sets
  /// `r` to the stored run and `existed`. False only on a store failure.
  virtual bool insert_or_get(RunRecord& r, bool& existed, std::string& error, int& code);
  virtual std::optional<RunRecord> get(const std::string& id) = 0;
  /// The run `owner` submitted with `request_id` (idempotency keys are per owner).
  virtual std::optional<RunRecord> find_by_request_id(const std::string& owner, const std::string& request_id) = 0;
  /// Bytes free for this process in the data dir's file system; -1 if unknown (PostgreSQL: -1).
  virtual double free_bytes() const = 0;
  /// Newest first, seq < before_seq (0: from the newest), optional state filter (0: all).
  virtual std::vector<RunRecord> list(int state, std::int64_t before_seq, int limit) = 0;
  /// The number of runs in `state` (a count only: no rows are read); -1 if the store failed.
  virtual std::int64_t count_runs(RunStateCode state) = 0;
  /// QUEUED and RUNNING runs, oldest first (crash recovery).
  virtual std::vector<RunRecord> unfinished() = 0;

  // Unfenced writes (one process owning every run: the SQLite server). A
  // multi-replica server uses the lease API instead.
  virtual bool mark_running(const std::string& id, std::int64_t start_ns, int attempts) = 0;
  /// Back to QUEUED with its partial trajectory removed (checkpoint for re-run);
  /// false, and nothing changed, for a run that has ended.
  virtual bool requeue(const std::string& id) = 0;
  /// `durable`: fsync it now even under Sync::kNormal (a run's last chunk).
  virtual bool append_chunk(const std::string& id, int index, const std::string& csv, bool durable = false) = 0;
  /// The last chunk (committed first), then the final state and summary: an
  /// ended run always has its whole trajectory.
  virtual bool finish(const std::string& id, RunStateCode state, std::int64_t end_ns, const std::string& summary,
                      const std::string& failure, double sim_time, int last_index, const std::string& last_chunk) = 0;
  /// Cancels a run that has not started; false if it is not QUEUED.
  virtual bool cancel_queued(const std::string& id, std::int64_t end_ns) = 0;
  /// Calls `f` with each trajectory chunk in order (until `f` returns false);
  /// false if the run has none. last_code() is kStoreOk unless a chunk could
  /// not be read (the database went away mid-way): the chunks handed to `f`
  /// are then not the whole result.
  virtual bool read_chunks(const std::string& id, const std::function<bool(const std::string&)>& f) = 0;

  // Leases (see the top of this file).
  /// Atomically takes the oldest run by seq that is QUEUED or RUNNING with an
  /// expired lease (cancel_requested is kept): RUNNING, attempts+1, epoch+1, lease owner
  /// `replica` until now+ttl (database clock), start time now; a partial
  /// trajectory of an earlier attempt is removed. kOk with `out` empty: none
  /// to take. PostgreSQL: SELECT ... FOR UPDATE SKIP LOCKED, one transaction.
  virtual Result claim(const std::string& replica, std::chrono::milliseconds ttl, std::optional<Claim>& out) = 0;
  /// The same for one run (QUEUED, or RUNNING with an expired lease): kOk
  /// with `out` empty when it cannot be taken (running elsewhere, ended).
  virtual Result claim_run(const std::string& id, const std::string& replica, std::chrono::milliseconds ttl,
                           std::optional<Claim>& out) = 0;
  /// Extends the lease to now+ttl; kFenced if it is lost (epoch moved on,
  /// the run ended or was re-queued). `cancel_requested` (if not null): a
  /// request_cancel() is pending for the run.
  virtual Result renew(Lease& lease, std::chrono::milliseconds ttl, bool* cancel_requested = nullptr) = 0;
  /// Fenced chunk write (kFenced: not written).
  virtual Result append_chunk(const Lease& lease, int index, const std::string& csv, bool durable = false) = 0;
  /// Fenced end (DONE, FAILED or CANCELLED) with its last chunk, in one
  /// transaction on PostgreSQL; the lease is released. Exactly one finish per
  /// run succeeds: a second one (or a stale one) gets kFenced.
  virtual Result finish(const Lease& lease, RunStateCode state, std::int64_t end_ns, const std::string& summary,
                        const std::string& failure, double sim_time, int last_index, const std::string& last_chunk) = 0;
  /// Fenced re-queue: back to QUEUED, lease released, partial trajectory removed.
  virtual Result requeue(const Lease& lease) = 0;
  /// Asks the replica running `id` to cancel it (it sees it in renew); false
  /// if the run has ended. For a QUEUED run use cancel_queued.
  virtual bool request_cancel(const std::string& id) = 0;
  /// Rows changed after `cursor` (version > cursor), in version order, at most `limit`.
  virtual std::vector<RunRecord> changes_since(std::int64_t cursor, int limit) = 0;
  static constexpr std::int64_t kChangesOverlap = 1000;
  /// The database answers (readiness). `detail`: why not.
  virtual bool ping(std::string& detail) = 0;

  // Sweeps.
  /// The sweep and all its sample runs in one transaction: all stored or none.
  virtual bool insert_sweep(SweepRecord& s, std::vector<RunRecord>& runs, std::string& error, int& code) = 0;
  virtual std::optional<SweepRecord> get_sweep(const std::string& id) = 0;
  virtual std::optional<SweepRecord> find_sweep_by_request_id(const std::string& owner, const std::string& request_id) = 0;
  /// Newest first, seq < before_seq (0: from the newest).
  virtual std::vector<SweepRecord> list_sweeps(std::int64_t before_seq, int limit) = 0;
  /// Sweeps not yet ended, oldest first (recovery).
  virtual std::vector<SweepRecord> unfinished_sweeps() = 0;
  /// The samples of a sweep, by point index.
  virtual std::vector<SweepSampleRecord> sweep_samples(const std::string& sweep_id) = 0;
  /// The sweep's samples by state (index: RunStateCode).
  virtual std::array<std::int64_t, 6> sweep_counts(const std::string& sweep_id) = 0;
  /// Newest first, seq < before_seq: the runs of one sweep (ListRuns with a sweep filter).
  virtual std::vector<RunRecord> list_sweep_runs(const std::string& sweep_id, int state, std::int64_t before_seq,
                                                 int limit) = 0;
  /// Marks the sweep's cancellation (kept across a restart); false if it has ended.
  virtual bool request_sweep_cancel(const std::string& id) = 0;
  /// Cancels those of `ids` still QUEUED, in one transaction; the ones it changed in `cancelled`.
  virtual bool cancel_queued_many(const std::vector<std::string>& ids, std::int64_t end_ns,
                                  std::vector<std::string>& cancelled) = 0;
  /// The end of a sweep (once: false if it had already ended).
  virtual bool finish_sweep(const std::string& id, RunStateCode state, std::int64_t end_ns,
                            const std::string& statistics) = 0;

  /// SQLite: PRAGMA integrity_check == "ok". PostgreSQL: the schema is at its version.
  virtual bool integrity_check(std::string& detail) = 0;

  /// The last failure's message (any thread's).
  virtual std::string last_error() = 0;
  /// The calling thread's last call's StoreCode (kStoreOk after a success).
  int last_code() const;

  // Test hooks (SQLite's group commit and checkpoints; 0 / no-op elsewhere).
  virtual long checkpoints() const { return 0; }
  virtual long max_batch() const { return 0; }
  virtual void set_commit_delay_for_test(std::chrono::microseconds) {}

 protected:
  /// Sets the calling thread's last_code().
  static void set_code(int code);
};

/// Where the store lives (`--store`, `--store-password-file`, `--data-dir`, `--sync`).
struct StoreOptions {
  /// "" or "sqlite": SQLite in data_dir. "postgres://..." or "postgresql://...":
  /// a libpq URI (host, port, dbname, user, sslmode=disable|require|verify-ca|
  /// verify-full with sslrootcert=..., ...). A password in it is refused: it
  /// comes from password_file, PGPASSWORD or PGPASSFILE (~/.pgpass).
  std::string uri;
  std::string data_dir;
  Store::Sync sync = Store::Sync::kNormal;
  std::string password_file;  ///< a file whose first line is the password ("" : libpq's environment)
  int statement_timeout_ms = 10000;  ///< PostgreSQL: statement_timeout of every connection
  int connect_timeout_s = 5;         ///< PostgreSQL: connect_timeout (unless the URI sets it)
  int pool_size = 8;                 ///< PostgreSQL: connections kept at most
  std::string application_name = "capture-server";
};

/// Opens the store `o` names (creating the SQLite files or migrating the
/// PostgreSQL schema). nullptr with `error` (no password in it) on failure.
std::unique_ptr<Store> open_store(const StoreOptions& o, std::string& error);
/// True for "postgres://..." and "postgresql://...".
bool is_postgres_uri(const std::string& uri);
/// `uri` with any password and password= parameter replaced by "***", for messages.
std::string redact_uri(const std::string& uri);
/// A message of libpq's URI parser for logs and errors: libpq quotes the piece of the URI it
/// could not read, whatever it holds (a password's value too), so every quoted piece becomes
/// "***"; then redact_uri's rule for key=value pairs.
std::string redact_uri_parse_error(const std::string& message);

const char* to_string(RunStateCode s);
bool is_terminal(RunStateCode s);
/// Now as the records hold their times: ns since the Unix epoch, by this process's system clock.
std::int64_t now_ns();

}  // namespace capture::server
