// The PostgreSQL store (`--store postgres://...`): one database shared by
// several server replicas. See server/store.h for the interface. Its code is
// server/postgres/: connection.cpp (the pool), schema.cpp (the URI check and
// the migrations), runs.cpp, sweeps.cpp and leases.cpp.
//
// Connections: a pool of at most StoreOptions::pool_size libpq connections,
// each taken by one call at a time (a mutex-guarded free list); statements
// are prepared once per connection. A connection found broken (PQstatus
// CONNECTION_BAD, or a failure in class 08 / 57P0x) is closed and replaced by
// a new connection when it is next taken, so a database restart fails the
// calls made meanwhile with kStoreUnavailable and the ones after it succeed:
// it never wedges the server. Every connection sets statement_timeout
// (StoreOptions) and idle_in_transaction_session_timeout; TCP keepalives and
// tcp_user_timeout (defaults the URI may override) end a connection whose
// peer vanished silently, and a call waits for a free connection at most
// connect_timeout + statement_timeout (then kStoreUnavailable).
//
// TLS: the URI's sslmode (and sslrootcert, sslcert, sslkey) go to libpq as
// they are: `sslmode=verify-full&sslrootcert=/path/ca.pem` checks the
// server's certificate and name. Credentials: the password comes from
// StoreOptions::password_file, or libpq's PGPASSWORD / PGPASSFILE (~/.pgpass):
// a URI with a password is refused, and messages name the URI redacted.
//
// Schema: versioned in table capture_schema(version); open() applies the
// missing migrations in one transaction under pg_advisory_xact_lock, so
// replicas starting together migrate once and the others wait, then see it.
#pragma once

#include <libpq-fe.h>

#include <condition_variable>
#include <mutex>

#include "server/store.h"

namespace capture::server {
namespace pg {
struct Param;
struct Out;
}  // namespace pg

class PostgresStore final : public Store {
 public:
  static std::unique_ptr<PostgresStore> open(const StoreOptions& o, std::string& error);
  ~PostgresStore() override;

  /// The schema version this build migrates to.
  static constexpr int kSchemaVersion = 2;

  const char* backend() const override { return "postgres"; }
  bool insert(RunRecord& r, std::string& error, int& code) override;
  std::optional<RunRecord> get(const std::string& id) override;
  std::optional<RunRecord> find_by_request_id(const std::string& owner, const std::string& request_id) override;
  double free_bytes() const override { return -1.0; }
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
  std::string last_error() override;

  /// Connections opened so far, resets included (for tests).
  long connects() const { return connects_; }
  /// Migrations this open() applied (for tests: concurrent starts migrate once).
  int migrated() const { return migrated_; }

  struct Conn;  ///< one pooled connection (server/postgres/sql.h)

 private:
  PostgresStore() = default;
  /// A connection for one call (opened or reset if needed); nullptr: unavailable (`why`).
  Conn* take(std::string& why);
  void give(Conn* c);
  Conn* connect(std::string& why);
  void set_error(const std::string& why);
  /// `msg` without the password (libpq may echo connection parameters).
  std::string scrub(std::string msg) const;
  /// One statement on a pooled connection; its outcome in last_code()/last_error().
  pg::Out run(const char* sql, const std::vector<pg::Param>& params);
  void note(const pg::Out& o);
  /// Closes the idle pooled sessions (after a connection was found lost).
  void drop_idle();
  Result claim_impl(const std::string& id, const std::string& replica, std::chrono::milliseconds ttl,
                    std::optional<Claim>& out);

  StoreOptions opt_;
  int migrated_ = 0;       ///< migrations this open applied (0: another replica, or an earlier start, did)
  std::string redacted_;   ///< the URI for messages
  std::string password_;   ///< from password_file ("" : libpq's environment)
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Conn*> free_;  ///< mu_
  int open_ = 0;             ///< connections in existence (mu_)
  long connects_ = 0;        ///< mu_
  std::mutex emu_;
  std::string last_error_;

  friend class PgCall;
};

}  // namespace capture::server
