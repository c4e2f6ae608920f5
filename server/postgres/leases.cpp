// The PostgreSQL store's leases: claims (SELECT ... FOR UPDATE SKIP LOCKED),
// renewals, and the writes fenced by the lease's epoch.
#include "server/store_postgres.h"

#include "server/postgres/sql.h"

namespace capture::server {

using namespace pg;

namespace {

/// The database's clock [ns since the Unix epoch]: leases never trust a replica's.
#define NOW_NS "(extract(epoch from clock_timestamp()) * 1000000000)::bigint"

/// The claim of the oldest claimable run ($3 = '') or of run $3, oldest first
/// by seq whether QUEUED or RUNNING with an expired lease (a dead replica's
/// runs do not wait behind the queue). SKIP LOCKED: replicas claiming at once
/// take different runs and never wait for each other. The claim keeps
/// cancel_requested: a CancelRun asked of the run's previous holder is honoured
/// by the new one. The removal of an earlier attempt's partial trajectory is
/// a separate statement of the same transaction (kClaimDeleteChunks): its
/// snapshot is taken after the row lock, so it also sees a chunk the old
/// attempt committed just before the claim locked the row.
constexpr const char* kClaim =
    "WITH pick AS (SELECT id FROM runs WHERE ($3 = '' OR id = $3) AND state IN (1, 2) AND "
    "(state = 1 OR lease_expiry_ns <= " NOW_NS ") ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED), "
    "u AS (UPDATE runs r SET state = 2, attempts = r.attempts + 1, epoch = r.epoch + 1, lease_owner = $1, "
    "lease_expiry_ns = " NOW_NS " + $2, start_time_ns = " NOW_NS ", "
    "version = nextval('run_versions') FROM pick WHERE r.id = pick.id RETURNING r.*) "
    "SELECT " RUN_COLUMNS " FROM u";
constexpr const char* kClaimDeleteChunks = "DELETE FROM chunks WHERE run_id = $1";

Store::Result result_of(const Out& o) {
  if (o.ok) return Store::Result::kOk;
  return o.code == kStoreUnavailable ? Store::Result::kUnavailable : Store::Result::kError;
}
}  // namespace

Store::Result PostgresStore::claim_impl(const std::string& id, const std::string& replica, std::chrono::milliseconds ttl,
                                        std::optional<Claim>& out) {
  out.reset();
  const std::int64_t ttl_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(ttl).count();
  // One transaction: the claim, then the removal of the earlier attempts' chunks.
  Out o;
  RunRecord rec;
  {
    PgCall pc(*this);
    auto step = [&](Out x) {
      o = std::move(x);
      return o.ok;
    };
    bool ok = step(pc.simple("BEGIN")) && step(pc.exec(kClaim, {B(replica), I(ttl_ns), B(id)}));
    const bool taken = ok && o.res.rows() == 1;
    if (taken) rec = run_row(o.res, 0);
    if (ok && taken) ok = step(pc.exec(kClaimDeleteChunks, {B(rec.id)}));
    if (ok) ok = step(pc.simple("COMMIT"));
    if (!ok) pc.rollback();
    if (ok && !taken) rec.id.clear();
  }
  if (!o.ok && o.code == kStoreUnavailable) drop_idle();
  note(o);
  if (!o.ok) return result_of(o);
  if (rec.id.empty()) return Result::kOk;
  Claim c;
  c.run = std::move(rec);
  c.lease = Lease{c.run.id, c.run.epoch, c.run.attempts, replica, c.run.lease_expiry_ns};
  out = std::move(c);
  return Result::kOk;
}

Store::Result PostgresStore::claim(const std::string& replica, std::chrono::milliseconds ttl, std::optional<Claim>& out) {
  return claim_impl("", replica, ttl, out);
}

Store::Result PostgresStore::claim_run(const std::string& id, const std::string& replica, std::chrono::milliseconds ttl,
                                       std::optional<Claim>& out) {
  if (id.empty()) {
    out.reset();
    return Result::kOk;
  }
  return claim_impl(id, replica, ttl, out);
}

Store::Result PostgresStore::renew(Lease& lease, std::chrono::milliseconds ttl, bool* cancel_requested) {
  const std::int64_t ttl_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(ttl).count();
  Out o = run("UPDATE runs SET lease_expiry_ns = " NOW_NS " + $3 WHERE id = $1 AND epoch = $2 AND state = 2 "
              "RETURNING lease_expiry_ns, cancel_requested",
              {B(lease.run_id), I(lease.epoch), I(ttl_ns)});
  if (!o.ok) return result_of(o);
  if (o.res.rows() == 0) {
    set_code(kStoreFenced);
    return Result::kFenced;
  }
  lease.expiry_ns = o.res.i64(0, 0);
  if (cancel_requested) *cancel_requested = o.res.b(0, 1);
  return Result::kOk;
}

Store::Result PostgresStore::append_chunk(const Lease& lease, int index, const std::string& csv, bool) {
  // FOR SHARE: a concurrent claim or re-queue of the run waits for this
  // write, or this write waits for it and then finds the epoch changed.
  Out o = run("WITH r AS (SELECT id FROM runs WHERE id = $1 AND epoch = $2 AND state = 2 FOR SHARE) "
              "INSERT INTO chunks (run_id, idx, csv) SELECT r.id, $3::bigint, $4::bytea FROM r "
              "ON CONFLICT (run_id, idx) DO UPDATE SET csv = EXCLUDED.csv",
              {B(lease.run_id), I(lease.epoch), I(index), B(csv)});
  if (!o.ok) return result_of(o);
  if (o.res.affected() == 0) {
    set_code(kStoreFenced);
    return Result::kFenced;
  }
  return Result::kOk;
}

Store::Result PostgresStore::finish(const Lease& lease, RunStateCode state, std::int64_t end_ns,
                                    const std::string& summary, const std::string& failure, double sim_time,
                                    int last_index, const std::string& last_chunk) {
  // One statement: the lease check (a row lock), the last chunk and the end
  // commit together. Two finishes under one epoch: the second waits for the
  // first's row lock, then finds the run ended (kFenced).
  Out o = run("WITH r AS (SELECT id FROM runs WHERE id = $1 AND epoch = $10 AND state = 2 FOR UPDATE), "
              "c AS (INSERT INTO chunks (run_id, idx, csv) SELECT r.id, $7::bigint, $8::bytea FROM r WHERE $9 "
              "ON CONFLICT (run_id, idx) DO UPDATE SET csv = EXCLUDED.csv) "
              "UPDATE runs SET state = $2, end_time_ns = $3, summary = $4, failure = $5, sim_time = $6, "
              "lease_owner = '', lease_expiry_ns = 0, version = nextval('run_versions') FROM r WHERE runs.id = r.id",
              {B(lease.run_id), I(static_cast<int>(state)), I(end_ns), B(summary), B(failure), D(sim_time),
               I(last_index), B(last_chunk), {last_chunk.empty() ? "false" : "true"}, I(lease.epoch)});
  if (!o.ok) return result_of(o);
  if (o.res.affected() == 0) {
    set_code(kStoreFenced);
    return Result::kFenced;
  }
  return Result::kOk;
}

Store::Result PostgresStore::requeue(const Lease& lease) {
  Out o = run("WITH u AS (UPDATE runs SET state = 1, lease_owner = '', lease_expiry_ns = 0, "
              "version = nextval('run_versions') WHERE id = $1 AND epoch = $2 AND state = 2 RETURNING id), "
              "d AS (DELETE FROM chunks WHERE run_id IN (SELECT id FROM u)) SELECT count(*) FROM u",
              {B(lease.run_id), I(lease.epoch)});
  if (!o.ok) return result_of(o);
  if (o.res.i64(0, 0) != 1) {
    set_code(kStoreFenced);
    return Result::kFenced;
  }
  return Result::kOk;
}

}  // namespace capture::server
