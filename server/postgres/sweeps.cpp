// The PostgreSQL store's sweeps: a sweep and its samples inserted in one
// transaction, their reads, counts and cancellation, and the sweep's end.
#include "server/store_postgres.h"

#include "server/postgres/sql.h"

namespace capture::server {

using namespace pg;

namespace {

#define SWEEP_COLUMNS \
  "id, seq, request_id, owner, state, sweep, name, points, create_time_ns, end_time_ns, cancel_requested, statistics, samples"

SweepRecord sweep_row(const Res& r, int i) {
  SweepRecord s;
  s.id = r.str(i, 0);
  s.seq = r.i64(i, 1);
  s.request_id = r.str(i, 2);
  s.owner = r.str(i, 3);
  s.state = static_cast<RunStateCode>(r.i64(i, 4));
  s.sweep = r.str(i, 5);
  s.name = r.str(i, 6);
  s.points = r.i64(i, 7);
  s.create_time_ns = r.i64(i, 8);
  s.end_time_ns = r.i64(i, 9);
  s.cancel_requested = r.b(i, 10);
  s.statistics = r.str(i, 11);
  s.samples = r.i64(i, 12);
  return s;
}

std::vector<SweepRecord> sweep_rows(const Out& o) {
  std::vector<SweepRecord> v;
  for (int i = 0; o.ok && i < o.res.rows(); ++i) v.push_back(sweep_row(o.res, i));
  return v;
}

/// A PostgreSQL array literal of text values.
std::string text_array(const std::vector<std::string>& xs) {
  std::string a = "{";
  for (std::size_t i = 0; i < xs.size(); ++i) {
    if (i) a += ',';
    a += '"';
    for (char c : xs[i]) {
      if (c == '"' || c == '\\') a += '\\';
      a += c;
    }
    a += '"';
  }
  return a + "}";
}

}  // namespace

bool PostgresStore::insert_sweep(SweepRecord& s, std::vector<RunRecord>& runs, std::string& error, int& code) {
  PgCall c(*this);
  auto done = [&](Out o) {
    c.rollback();
    note(o);
    code = o.code;
    error = o.error;
    return false;
  };
  if (Out b = c.simple("BEGIN"); !b.ok) return done(std::move(b));
  Out so = c.exec("INSERT INTO sweeps (id, request_id, owner, state, sweep, name, points, create_time_ns, samples) "
                  "VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9) RETURNING seq",
                  {B(s.id), NullOr(s.request_id), B(s.owner), I(static_cast<int>(s.state)), B(s.sweep), B(s.name),
                   I(s.points), I(s.create_time_ns), I(s.samples)});
  if (!so.ok) return done(std::move(so));
  std::vector<std::pair<std::int64_t, std::int64_t>> keys;
  for (RunRecord& r : runs) {
    Out ro = c.exec(kInsertRun, run_params(r));
    if (!ro.ok) return done(std::move(ro));
    keys.emplace_back(ro.res.i64(0, 0), ro.res.i64(0, 1));
  }
  if (Out cm = c.simple("COMMIT"); !cm.ok) return done(std::move(cm));
  s.seq = so.res.i64(0, 0);
  for (std::size_t i = 0; i < runs.size(); ++i) std::tie(runs[i].seq, runs[i].version) = keys[i];
  Out ok;
  ok.ok = true;
  note(ok);
  code = kStoreOk;
  error.clear();
  return true;
}

// ---- sweeps ----

std::optional<SweepRecord> PostgresStore::get_sweep(const std::string& id) {
  auto v = sweep_rows(run("SELECT " SWEEP_COLUMNS " FROM sweeps WHERE id = $1", {B(id)}));
  if (v.empty()) return std::nullopt;
  return std::move(v.front());
}

std::optional<SweepRecord> PostgresStore::find_sweep_by_request_id(const std::string& owner,
                                                                   const std::string& request_id) {
  auto v = sweep_rows(
      run("SELECT " SWEEP_COLUMNS " FROM sweeps WHERE owner = $1 AND request_id = $2", {B(owner), B(request_id)}));
  if (v.empty()) return std::nullopt;
  return std::move(v.front());
}

std::vector<SweepRecord> PostgresStore::list_sweeps(std::int64_t before_seq, int limit) {
  return sweep_rows(run("SELECT " SWEEP_COLUMNS " FROM sweeps WHERE ($1 = 0 OR seq < $1) ORDER BY seq DESC LIMIT $2",
                        {I(before_seq), I(limit)}));
}

std::vector<SweepRecord> PostgresStore::unfinished_sweeps() {
  return sweep_rows(run("SELECT " SWEEP_COLUMNS " FROM sweeps WHERE state IN (1, 2) ORDER BY seq ASC", {}));
}

std::vector<SweepSampleRecord> PostgresStore::sweep_samples(const std::string& sweep_id) {
  Out o = run("SELECT id, sweep_point, state, summary, failure, sweep_solver FROM runs WHERE sweep_id = $1 AND "
              "sweep_id <> '' ORDER BY sweep_point ASC, sweep_solver ASC",
              {B(sweep_id)});
  std::vector<SweepSampleRecord> out;
  for (int i = 0; o.ok && i < o.res.rows(); ++i) {
    SweepSampleRecord r;
    r.run_id = o.res.str(i, 0);
    r.point = o.res.i64(i, 1);
    r.state = static_cast<RunStateCode>(o.res.i64(i, 2));
    r.summary = o.res.str(i, 3);
    r.failure = o.res.str(i, 4);
    r.solver = static_cast<int>(o.res.i64(i, 5));
    out.push_back(std::move(r));
  }
  return out;
}

std::array<std::int64_t, 6> PostgresStore::sweep_counts(const std::string& sweep_id) {
  Out o = run("SELECT state, count(*) FROM runs WHERE sweep_id = $1 AND sweep_id <> '' GROUP BY state", {B(sweep_id)});
  std::array<std::int64_t, 6> n{};
  for (int i = 0; o.ok && i < o.res.rows(); ++i) {
    const std::int64_t state = o.res.i64(i, 0);
    if (state >= 1 && state <= 5) n[static_cast<std::size_t>(state)] = o.res.i64(i, 1);
  }
  return n;
}

std::vector<RunRecord> PostgresStore::list_sweep_runs(const std::string& sweep_id, int state, std::int64_t before_seq,
                                                      int limit) {
  return run_rows(run("SELECT " RUN_COLUMNS " FROM runs WHERE sweep_id = $4 AND sweep_id <> '' AND ($1 = 0 OR state = $1) "
                      "AND ($2 = 0 OR seq < $2) ORDER BY seq DESC LIMIT $3",
                      {I(state), I(before_seq), I(limit), B(sweep_id)}));
}

bool PostgresStore::request_sweep_cancel(const std::string& id) {
  Out o = run("UPDATE sweeps SET cancel_requested = true WHERE id = $1 AND state IN (1, 2)", {B(id)});
  return o.ok && o.res.affected() == 1;
}

bool PostgresStore::cancel_queued_many(const std::vector<std::string>& ids, std::int64_t end_ns,
                                       std::vector<std::string>& cancelled) {
  Out o = run("UPDATE runs SET state = 5, end_time_ns = $2, version = nextval('run_versions') "
              "WHERE id = ANY($1::text[]) AND state = 1 RETURNING id",
              {{text_array(ids), false, false}, I(end_ns)});
  if (!o.ok) return false;
  std::vector<std::string> changed;
  for (int i = 0; i < o.res.rows(); ++i) changed.push_back(o.res.str(i, 0));
  cancelled = std::move(changed);
  return true;
}

bool PostgresStore::finish_sweep(const std::string& id, RunStateCode state, std::int64_t end_ns,
                                 const std::string& statistics) {
  Out o = run("UPDATE sweeps SET state = $2, end_time_ns = $3, statistics = $4 WHERE id = $1 AND state IN (1, 2)",
              {B(id), I(static_cast<int>(state)), I(end_ns), B(statistics)});
  return o.ok && o.res.affected() == 1;
}

}  // namespace capture::server
