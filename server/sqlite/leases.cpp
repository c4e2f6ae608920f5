// The SQLite store's leases. One process: the writer thread orders the
// runs-file writes; fence_mu_ orders each lease check with the chunk write
// it guards, and a claim's or re-queue's removal of the partial trajectory.
#include "server/store_sqlite.h"

#include "server/sqlite/sql.h"

namespace capture::server {

using namespace sqlite;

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
  const std::int64_t now = now_ns();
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
  const std::int64_t until = now_ns() + std::chrono::duration_cast<std::chrono::nanoseconds>(ttl).count();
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
  if (!last_chunk.empty() && !append_chunk(lease.run_id, last_index, last_chunk, /*durable=*/true))
    return Result::kError;
  return fenced_update(
      "UPDATE runs SET state = ?, end_time_ns = ?, summary = ?, failure = ?, sim_time = ?, lease_owner = '', "
      "lease_expiry_ns = 0, version = ? WHERE id = ? AND epoch = ? AND state = 2",
      [&](Stmt& st) {
        st.i64(1, static_cast<int>(state)).i64(2, end_ns).blob(3, summary).text(4, failure).real(5, sim_time);
        st.i64(6, next_version()).text(7, lease.run_id).i64(8, lease.epoch);
      });
}

Store::Result SqliteStore::requeue(const Lease& lease) {
  std::lock_guard fk(fence_mu_);
  const Result r = fenced_update(
      "UPDATE runs SET state = 1, lease_owner = '', lease_expiry_ns = 0, version = ? "
      "WHERE id = ? AND epoch = ? AND state = 2",
      [&](Stmt& up) { up.i64(1, next_version()).text(2, lease.run_id).i64(3, lease.epoch); });
  if (r != Result::kOk) return r;
  return delete_chunks(lease.run_id) ? Result::kOk : Result::kError;
}

Store::Result SqliteStore::fenced_update(const char* sql, const std::function<void(Stmt&)>& bind) {
  bool changed = false;
  const bool ok = write([&](sqlite3* db) {
    Stmt st(db, sql);
    bind(st);
    if (!st.done()) return false;
    changed = sqlite3_changes(db) == 1;
    return true;
  }, Lead::kWriterThread);
  if (!ok) return Result::kError;
  if (changed) return Result::kOk;
  set_code(kStoreFenced);
  return Result::kFenced;
}

bool SqliteStore::ping(std::string& detail) {
  detail = "ok";
  return true;
}

}  // namespace capture::server
