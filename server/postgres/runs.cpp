// The PostgreSQL store's runs: inserts, reads, the unfenced writes, the
// trajectory chunks and the change feed.
#include "server/store_postgres.h"

#include "server/postgres/sql.h"

namespace capture::server {

using namespace pg;

RunRecord pg::run_row(const Res& r, int i) {
  RunRecord x;
  x.id = r.str(i, 0);
  x.seq = r.i64(i, 1);
  x.request_id = r.str(i, 2);
  x.state = static_cast<RunStateCode>(r.i64(i, 3));
  x.scenario = r.str(i, 4);
  x.scenario_name = r.str(i, 5);
  x.create_time_ns = r.i64(i, 6);
  x.start_time_ns = r.i64(i, 7);
  x.end_time_ns = r.i64(i, 8);
  x.failure = r.str(i, 9);
  x.summary = r.str(i, 10);
  x.attempts = static_cast<int>(r.i64(i, 11));
  x.sim_time = r.f64(i, 12);
  x.owner = r.str(i, 13);
  x.robot_kind = r.str(i, 14);
  x.joint_count = static_cast<int>(r.i64(i, 15));
  x.sweep_id = r.str(i, 16);
  x.sweep_point = r.i64(i, 17);
  x.sweep_solver = static_cast<int>(r.i64(i, 18));
  x.epoch = r.i64(i, 19);
  x.lease_owner = r.str(i, 20);
  x.lease_expiry_ns = r.i64(i, 21);
  x.version = r.i64(i, 22);
  x.cancel_requested = r.b(i, 23);
  return x;
}

std::vector<RunRecord> pg::run_rows(const Out& o) {
  std::vector<RunRecord> v;
  for (int i = 0; o.ok && i < o.res.rows(); ++i) v.push_back(run_row(o.res, i));
  return v;
}

const char* const pg::kInsertRun =
    "INSERT INTO runs (id, request_id, state, scenario, scenario_name, create_time_ns, owner, robot_kind, joint_count, "
    "sweep_id, sweep_point, sweep_solver) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12) "
    "RETURNING seq, version";
std::vector<Param> pg::run_params(const RunRecord& r) {
  return {B(r.id),           NullOr(r.request_id), I(static_cast<int>(r.state)), B(r.scenario),
          B(r.scenario_name), I(r.create_time_ns),  B(r.owner),                   B(r.robot_kind),
          I(r.joint_count),   B(r.sweep_id),        I(r.sweep_point),             I(r.sweep_solver)};
}

bool PostgresStore::insert(RunRecord& r, std::string& error, int& code) {
  Out o = run(kInsertRun, run_params(r));
  code = o.ok ? kStoreOk : o.code;
  error = o.error;
  if (!o.ok) return false;
  r.seq = o.res.i64(0, 0);
  r.version = o.res.i64(0, 1);
  return true;
}

std::optional<RunRecord> PostgresStore::get(const std::string& id) {
  auto v = run_rows(run("SELECT " RUN_COLUMNS " FROM runs WHERE id = $1", {B(id)}));
  if (v.empty()) return std::nullopt;
  return std::move(v.front());
}

std::optional<RunRecord> PostgresStore::find_by_request_id(const std::string& owner, const std::string& request_id) {
  auto v = run_rows(run("SELECT " RUN_COLUMNS " FROM runs WHERE owner = $1 AND request_id = $2", {B(owner), B(request_id)}));
  if (v.empty()) return std::nullopt;
  return std::move(v.front());
}

std::vector<RunRecord> PostgresStore::list(int state, std::int64_t before_seq, int limit) {
  return run_rows(run("SELECT " RUN_COLUMNS " FROM runs WHERE ($1 = 0 OR state = $1) AND ($2 = 0 OR seq < $2) "
                      "ORDER BY seq DESC LIMIT $3",
                      {I(state), I(before_seq), I(limit)}));
}

std::int64_t PostgresStore::count_runs(RunStateCode state) {
  Out o = run("SELECT count(*)::bigint FROM runs WHERE state = $1", {I(static_cast<int>(state))});
  if (!o.ok || o.res.rows() != 1) return -1;
  return o.res.i64(0, 0);
}

std::vector<RunRecord> PostgresStore::unfinished() {
  return run_rows(run("SELECT " RUN_COLUMNS " FROM runs WHERE state IN (1, 2) ORDER BY seq ASC", {}));
}

bool PostgresStore::mark_running(const std::string& id, std::int64_t start_ns, int attempts) {
  Out o = run("UPDATE runs SET state = 2, start_time_ns = $2, attempts = $3, epoch = epoch + 1, "
              "version = nextval('run_versions') WHERE id = $1 AND state = 1",
              {B(id), I(start_ns), I(attempts)});
  return o.ok && o.res.affected() == 1;
}

bool PostgresStore::requeue(const std::string& id) {
  // One statement, so the state and the chunks change together.
  Out o = run("WITH u AS (UPDATE runs SET state = 1, lease_owner = '', lease_expiry_ns = 0, "
              "version = nextval('run_versions') WHERE id = $1 AND state IN (1, 2) RETURNING id), "
              "d AS (DELETE FROM chunks WHERE run_id IN (SELECT id FROM u)) SELECT count(*) FROM u",
              {B(id)});
  return o.ok && o.res.i64(0, 0) == 1;
}

bool PostgresStore::append_chunk(const std::string& id, int index, const std::string& csv, bool) {
  // Every commit is durable (synchronous_commit): `durable` needs nothing more.
  Out o = run("INSERT INTO chunks (run_id, idx, csv) VALUES ($1, $2, $3) "
              "ON CONFLICT (run_id, idx) DO UPDATE SET csv = EXCLUDED.csv",
              {B(id), I(index), B(csv)});
  return o.ok;
}

bool PostgresStore::finish(const std::string& id, RunStateCode state, std::int64_t end_ns, const std::string& summary,
                           const std::string& failure, double sim_time, int last_index, const std::string& last_chunk) {
  Out o = run("WITH c AS (INSERT INTO chunks (run_id, idx, csv) SELECT $1::text, $7::bigint, $8::bytea WHERE $9 "
              "ON CONFLICT (run_id, idx) DO UPDATE SET csv = EXCLUDED.csv) "
              "UPDATE runs SET state = $2, end_time_ns = $3, summary = $4, failure = $5, sim_time = $6, "
              "lease_owner = '', lease_expiry_ns = 0, version = nextval('run_versions') WHERE id = $1",
              {B(id), I(static_cast<int>(state)), I(end_ns), B(summary), B(failure), D(sim_time), I(last_index),
               B(last_chunk), {last_chunk.empty() ? "false" : "true"}});
  return o.ok && o.res.affected() == 1;
}

bool PostgresStore::cancel_queued(const std::string& id, std::int64_t end_ns) {
  Out o = run("UPDATE runs SET state = 5, end_time_ns = $2, version = nextval('run_versions') WHERE id = $1 AND state = 1",
              {B(id), I(end_ns)});
  return o.ok && o.res.affected() == 1;
}

bool PostgresStore::read_chunks(const std::string& id, const std::function<bool(const std::string&)>& f) {
  // One chunk per query, so a slow reader never holds a connection. A failed
  // query leaves its code in last_code(): the caller tells a cut from the end.
  for (int idx = 0;; ++idx) {
    std::string chunk;
    {
      Out o = run("SELECT csv FROM chunks WHERE run_id = $1 AND idx = $2", {B(id), I(idx)});
      if (!o.ok || o.res.rows() == 0) return idx > 0;
      chunk = o.res.str(0, 0);
    }
    if (!f(chunk)) return true;
  }
}

bool PostgresStore::request_cancel(const std::string& id) {
  Out o = run("UPDATE runs SET cancel_requested = true, version = nextval('run_versions') WHERE id = $1 AND state IN (1, 2)",
              {B(id)});
  return o.ok && o.res.affected() == 1;
}

std::vector<RunRecord> PostgresStore::changes_since(std::int64_t cursor, int limit) {
  return run_rows(run("SELECT " RUN_COLUMNS " FROM runs WHERE version > $1 ORDER BY version LIMIT $2", {I(cursor), I(limit)}));
}

bool PostgresStore::ping(std::string& detail) {
  Out o = run("SELECT 1", {});
  detail = o.ok ? "ok" : o.error;
  return o.ok;
}

}  // namespace capture::server
