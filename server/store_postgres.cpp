#include "server/store_postgres.h"

#include <endian.h>

#include <cstring>
#include <fstream>
#include <functional>
#include <string_view>
#include <unordered_set>
#include <utility>

namespace capture::server {
namespace pg {

/// The database's clock [ns since the Unix epoch]: leases never trust a replica's.
#define NOW_NS "(extract(epoch from clock_timestamp()) * 1000000000)::bigint"

/// pg_advisory_xact_lock key of the schema migrations ("capture" in ASCII).
constexpr const char* kMigrationLock = "SELECT pg_advisory_xact_lock(27991702373741157)";

/// Migration n (index n-1): applied in order, each in the transaction that records it.
constexpr const char* kMigrations[] = {
    // 1: issue 22, the tables of the SQLite store plus leases and change versions.
    R"(
CREATE SEQUENCE run_versions;
CREATE TABLE runs (
  seq bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  id text NOT NULL UNIQUE,
  request_id text,
  state bigint NOT NULL,
  scenario bytea NOT NULL,
  scenario_name text NOT NULL DEFAULT '',
  create_time_ns bigint NOT NULL,
  start_time_ns bigint NOT NULL DEFAULT 0,
  end_time_ns bigint NOT NULL DEFAULT 0,
  failure text NOT NULL DEFAULT '',
  summary bytea NOT NULL DEFAULT '',
  attempts bigint NOT NULL DEFAULT 0,
  sim_time double precision NOT NULL DEFAULT 0,
  owner text NOT NULL DEFAULT '',
  robot_kind text NOT NULL DEFAULT 'planar',
  joint_count bigint NOT NULL DEFAULT 0,
  sweep_id text NOT NULL DEFAULT '',
  sweep_point bigint NOT NULL DEFAULT 0,
  sweep_solver bigint NOT NULL DEFAULT 0,
  epoch bigint NOT NULL DEFAULT 0,
  lease_owner text NOT NULL DEFAULT '',
  lease_expiry_ns bigint NOT NULL DEFAULT 0,
  version bigint NOT NULL DEFAULT nextval('run_versions'),
  cancel_requested boolean NOT NULL DEFAULT false
);
CREATE INDEX runs_state ON runs (state, seq);
CREATE UNIQUE INDEX runs_owner_request_id ON runs (owner, request_id) WHERE request_id IS NOT NULL AND request_id <> '';
CREATE INDEX runs_sweep ON runs (sweep_id, sweep_point) WHERE sweep_id <> '';
CREATE INDEX runs_version ON runs (version);
CREATE TABLE chunks (
  run_id text NOT NULL,
  idx bigint NOT NULL,
  csv bytea NOT NULL,
  PRIMARY KEY (run_id, idx)
);
CREATE TABLE sweeps (
  seq bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  id text NOT NULL UNIQUE,
  request_id text,
  owner text NOT NULL DEFAULT '',
  state bigint NOT NULL,
  sweep bytea NOT NULL,
  name text NOT NULL DEFAULT '',
  points bigint NOT NULL,
  samples bigint NOT NULL,
  create_time_ns bigint NOT NULL,
  end_time_ns bigint NOT NULL DEFAULT 0,
  cancel_requested boolean NOT NULL DEFAULT false,
  statistics bytea NOT NULL DEFAULT ''
);
CREATE UNIQUE INDEX sweeps_owner_request_id ON sweeps (owner, request_id) WHERE request_id IS NOT NULL AND request_id <> '';
)",
    // 2: claims take the oldest unfinished run by seq (QUEUED or RUNNING with an
    // expired lease); an idle poll then reads only the unfinished rows.
    "CREATE INDEX IF NOT EXISTS runs_unfinished ON runs (seq) WHERE state IN (1, 2)",
};
static_assert(sizeof(kMigrations) / sizeof(kMigrations[0]) == PostgresStore::kSchemaVersion);

#define RUN_COLUMNS                                                                                                   \
  "id, seq, request_id, state, scenario, scenario_name, create_time_ns, start_time_ns, end_time_ns, failure, summary, " \
  "attempts, sim_time, owner, robot_kind, joint_count, sweep_id, sweep_point, sweep_solver, epoch, lease_owner, "      \
  "lease_expiry_ns, version, cancel_requested"
#define SWEEP_COLUMNS \
  "id, seq, request_id, owner, state, sweep, name, points, create_time_ns, end_time_ns, cancel_requested, statistics, samples"

/// One statement parameter: bytes sent in binary format (text, bytea), or a number in text format.
struct Param {
  std::string v;
  bool binary = false;
  bool null = false;
};
Param B(const std::string& s) { return {s, true, false}; }
Param I(std::int64_t x) { return {std::to_string(x), false, false}; }
Param D(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return {buf, false, false};
}
Param NullOr(const std::string& s) { return {s, true, s.empty()}; }

/// A result in binary format.
class Res {
 public:
  Res() = default;
  explicit Res(PGresult* r) : r_(r) {}
  Res(Res&& o) noexcept : r_(std::exchange(o.r_, nullptr)) {}
  Res& operator=(Res&& o) noexcept {
    std::swap(r_, o.r_);
    return *this;
  }
  ~Res() { PQclear(r_); }
  PGresult* get() const { return r_; }
  int rows() const { return r_ ? PQntuples(r_) : 0; }
  long affected() const {
    const char* n = r_ ? PQcmdTuples(r_) : nullptr;
    return n && *n ? std::atol(n) : 0;
  }
  std::string str(int row, int col) const {
    if (PQgetisnull(r_, row, col)) return {};
    return std::string(PQgetvalue(r_, row, col), static_cast<std::size_t>(PQgetlength(r_, row, col)));
  }
  std::int64_t i64(int row, int col) const {
    if (PQgetisnull(r_, row, col)) return 0;
    const char* p = PQgetvalue(r_, row, col);
    const int n = PQgetlength(r_, row, col);
    if (n == 8) {
      std::uint64_t v;
      std::memcpy(&v, p, 8);
      return static_cast<std::int64_t>(be64toh(v));
    }
    if (n == 4) {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return static_cast<std::int32_t>(be32toh(v));
    }
    return 0;
  }
  double f64(int row, int col) const {
    const std::int64_t bits = i64(row, col);
    double d;
    std::memcpy(&d, &bits, 8);
    return d;
  }
  bool b(int row, int col) const { return !PQgetisnull(r_, row, col) && PQgetvalue(r_, row, col)[0] != 0; }

 private:
  PGresult* r_ = nullptr;
};

/// A statement's outcome.
struct Out {
  bool ok = false;
  int code = kStoreOk;
  std::string error;
  Res res;
  /// The server ended the session (57P01/57P02) before the statement ran: running it again is safe.
  bool terminated = false;
};

RunRecord run_row(const Res& r, int i) {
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

std::vector<RunRecord> run_rows(const Out& o) {
  std::vector<RunRecord> v;
  for (int i = 0; o.ok && i < o.res.rows(); ++i) v.push_back(run_row(o.res, i));
  return v;
}

std::vector<SweepRecord> sweep_rows(const Out& o) {
  std::vector<SweepRecord> v;
  for (int i = 0; o.ok && i < o.res.rows(); ++i) v.push_back(sweep_row(o.res, i));
  return v;
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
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

}  // namespace pg
using namespace pg;

struct PostgresStore::Conn {
  PGconn* pg = nullptr;
  std::unordered_set<std::string> prepared;  ///< statement names prepared on this session
  bool broken = false;                       ///< reconnect before the next use
  ~Conn() {
    if (pg) PQfinish(pg);
  }
};

/// One call's connection, given back to the pool at the end of the scope, and
/// the statements it runs (prepared once per session, binary results).
class PgCall {
 public:
  explicit PgCall(PostgresStore& s) : s_(s) { c_ = s_.take(why_); }
  ~PgCall() {
    if (c_) s_.give(c_);
  }
  /// Not connected: the outcome every statement then has.
  Out unavailable() const {
    Out o;
    o.code = kStoreUnavailable;
    o.error = "the database is unavailable: " + why_;
    return o;
  }
  bool connected() const { return c_ != nullptr; }

  Out exec(const char* sql, const std::vector<Param>& params) {
    if (!c_) return unavailable();
    std::string name = std::to_string(std::hash<std::string_view>{}(sql));
    name.insert(name.begin(), 'c');
    if (!c_->prepared.count(name)) {
      Res p(PQprepare(c_->pg, name.c_str(), sql, static_cast<int>(params.size()), nullptr));
      if (PQresultStatus(p.get()) != PGRES_COMMAND_OK) return fail(p.get());
      c_->prepared.insert(name);
    }
    std::vector<const char*> values;
    std::vector<int> lengths, formats;
    for (const Param& p : params) {
      values.push_back(p.null ? nullptr : p.v.data());
      lengths.push_back(static_cast<int>(p.v.size()));
      formats.push_back(p.binary ? 1 : 0);
    }
    Res r(PQexecPrepared(c_->pg, name.c_str(), static_cast<int>(params.size()), values.data(), lengths.data(),
                         formats.data(), 1));
    const auto st = PQresultStatus(r.get());
    if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) return fail(r.get());
    Out o;
    o.ok = true;
    o.res = std::move(r);
    return o;
  }
  /// A statement without parameters or results (BEGIN, COMMIT, SET ...).
  Out simple(const char* sql) {
    if (!c_) return unavailable();
    Res r(PQexec(c_->pg, sql));
    const auto st = PQresultStatus(r.get());
    if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) return fail(r.get());
    Out o;
    o.ok = true;
    return o;
  }
  /// Rolls back an open transaction (if the session is still there).
  void rollback() {
    if (c_ && !c_->broken && PQtransactionStatus(c_->pg) != PQTRANS_IDLE) {
      PGresult* r = PQexec(c_->pg, "ROLLBACK");
      PQclear(r);
    }
  }

 private:
  Out fail(PGresult* r) {
    Out o;
    o.error = s_.scrub(trim(PQerrorMessage(c_->pg)));
    const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
    const std::string sqlstate = state ? state : "";
    if (PQstatus(c_->pg) == CONNECTION_BAD || sqlstate.empty() || sqlstate.rfind("08", 0) == 0 ||
        sqlstate == "57P01" || sqlstate == "57P02" || sqlstate == "57P03" || sqlstate == "53300") {
      c_->broken = true;
      o.code = kStoreUnavailable;
      o.terminated = sqlstate == "57P01" || sqlstate == "57P02";
      o.error = "the database is unavailable: " + o.error;
    } else if (sqlstate.rfind("23", 0) == 0) {
      o.code = kStoreConstraint;
    } else if (sqlstate.rfind("22", 0) == 0) {  // data exception: the same request fails again
      o.code = kStoreInvalidData;
    } else if (sqlstate == "53100") {
      o.code = kStoreFull;
    } else if (sqlstate == "25006") {
      o.code = kStoreReadOnly;
    } else if (sqlstate == "57014" || sqlstate == "40001" || sqlstate == "40P01" || sqlstate == "55P03") {
      o.code = kStoreBusy;
    } else {
      o.code = kStoreError;
    }
    if (!sqlstate.empty()) o.error += " (SQLSTATE " + sqlstate + ")";
    return o;
  }
  PostgresStore& s_;
  PostgresStore::Conn* c_ = nullptr;
  std::string why_;
};

std::string PostgresStore::scrub(std::string msg) const {
  if (password_.size() >= 1)
    for (std::size_t p = 0; (p = msg.find(password_, p)) != std::string::npos;) msg.replace(p, password_.size(), "***");
  return msg;
}

std::unique_ptr<PostgresStore> PostgresStore::open(const StoreOptions& o, std::string& error) {
  std::unique_ptr<PostgresStore> s(new PostgresStore);
  s->opt_ = o;
  s->redacted_ = redact_uri(o.uri);
  // Credentials never on the command line: a password in the URI is refused.
  char* perr = nullptr;
  PQconninfoOption* opts = PQconninfoParse(o.uri.c_str(), &perr);
  if (!opts) {
    error = "--store " + s->redacted_ + ": not a valid PostgreSQL URI" + (perr ? ": " + redact_uri(trim(perr)) : "");
    PQfreemem(perr);
    return nullptr;
  }
  bool has_password = false;
  for (PQconninfoOption* p = opts; p->keyword; ++p)
    if ((std::strcmp(p->keyword, "password") == 0 || std::strcmp(p->keyword, "sslpassword") == 0) && p->val && *p->val)
      has_password = true;
  PQconninfoFree(opts);
  if (has_password) {
    error = "--store " + s->redacted_ +
            ": the URI holds a password (password or sslpassword); pass it with --store-password-file, PGPASSWORD or PGPASSFILE instead";
    return nullptr;
  }
  if (!o.password_file.empty()) {
    std::ifstream in(o.password_file);
    if (!in || !std::getline(in, s->password_)) {
      error = "--store-password-file " + o.password_file + ": cannot read it";
      return nullptr;
    }
    s->password_ = trim(s->password_);
  }
  // The first connection, then the migrations under the advisory lock.
  PgCall c(*s);
  if (!c.connected()) {
    error = "--store " + s->redacted_ + ": " + c.unavailable().error;
    return nullptr;
  }
  auto failed = [&](const Out& out, const char* what) {
    error = "--store " + s->redacted_ + ": " + what + ": " + out.error;
    c.rollback();
    return nullptr;
  };
  if (Out b = c.simple("BEGIN"); !b.ok) return failed(b, "schema migration");
  // The lock may be held for a while by a replica migrating a big table: no statement timeout here.
  if (Out t = c.simple("SET LOCAL statement_timeout = 0"); !t.ok) return failed(t, "schema migration");
  if (Out l = c.simple(kMigrationLock); !l.ok) return failed(l, "schema migration lock");
  if (Out t = c.simple("CREATE TABLE IF NOT EXISTS capture_schema (version integer PRIMARY KEY, "
                       "applied timestamptz NOT NULL DEFAULT clock_timestamp())");
      !t.ok)
    return failed(t, "schema table");
  Out v = c.exec("SELECT coalesce(max(version), 0)::bigint FROM capture_schema", {});
  if (!v.ok) return failed(v, "schema version");
  const std::int64_t have = v.res.i64(0, 0);
  if (have > kSchemaVersion) {
    c.rollback();
    error = "--store " + s->redacted_ + ": the database has schema version " + std::to_string(have) +
            ", newer than this server's (" + std::to_string(kSchemaVersion) + "): upgrade the server";
    return nullptr;
  }
  for (std::int64_t n = have + 1; n <= kSchemaVersion; ++n) {
    if (Out m = c.simple(kMigrations[n - 1]); !m.ok) return failed(m, "schema migration");
    if (Out r = c.exec("INSERT INTO capture_schema (version) VALUES ($1)", {I(n)}); !r.ok)
      return failed(r, "schema migration");
  }
  if (Out cm = c.simple("COMMIT"); !cm.ok) return failed(cm, "schema migration");
  s->migrated_ = kSchemaVersion - have;
  return s;
}

PostgresStore::~PostgresStore() {
  std::lock_guard lk(mu_);
  for (Conn* c : free_) delete c;
  free_.clear();
}

PostgresStore::Conn* PostgresStore::connect(std::string& why) {
  auto* c = new Conn;
  const std::string timeout = std::to_string(opt_.connect_timeout_s);
  // TCP keepalives and tcp_user_timeout: a connection whose peer vanished
  // silently (a node lost, a partition) fails within ~11 s idle, or
  // statement_timeout + 5 s with data unacknowledged, instead of hanging.
  const std::string user_timeout = std::to_string(std::max(0, opt_.statement_timeout_ms) + 5000);
  // Defaults first: the URI's own values override them; the password last.
  std::vector<const char*> keys{"connect_timeout", "application_name", "keepalives", "keepalives_idle",
                                "keepalives_interval", "keepalives_count", "tcp_user_timeout", "dbname"};
  std::vector<const char*> vals{timeout.c_str(), opt_.application_name.c_str(), "1", "5", "2", "3",
                                user_timeout.c_str(), opt_.uri.c_str()};
  if (!password_.empty()) {
    keys.push_back("password");
    vals.push_back(password_.c_str());
  }
  keys.push_back(nullptr);
  vals.push_back(nullptr);
  c->pg = PQconnectdbParams(keys.data(), vals.data(), 1);
  {
    std::lock_guard lk(mu_);
    ++connects_;
  }
  if (PQstatus(c->pg) != CONNECTION_OK) {
    why = scrub(trim(PQerrorMessage(c->pg)));
    delete c;
    return nullptr;
  }
  const std::string set = "SET statement_timeout = " + std::to_string(opt_.statement_timeout_ms) +
                          "; SET idle_in_transaction_session_timeout = 60000";
  PGresult* r = PQexec(c->pg, set.c_str());
  const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
  PQclear(r);
  if (!ok) {
    why = scrub(trim(PQerrorMessage(c->pg)));
    delete c;
    return nullptr;
  }
  return c;
}

PostgresStore::Conn* PostgresStore::take(std::string& why) {
  Conn* c = nullptr;
  {
    std::unique_lock lk(mu_);
    // Every session busy: wait at most a connect and a statement timeout (a
    // session held by a call that hangs must not wedge every other caller).
    const auto patience = std::chrono::seconds(std::max(1, opt_.connect_timeout_s)) +
                          std::chrono::milliseconds(std::max(0, opt_.statement_timeout_ms));
    if (!cv_.wait_for(lk, patience, [&] { return !free_.empty() || open_ < std::max(1, opt_.pool_size); })) {
      why = "no free connection to " + redacted_ + " within " +
            std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(patience).count()) +
            " ms (all " + std::to_string(std::max(1, opt_.pool_size)) + " busy)";
      return nullptr;
    }
    if (!free_.empty()) {
      c = free_.back();
      free_.pop_back();
    } else {
      ++open_;
    }
  }
  // A broken session (the server restarted, the network dropped) is replaced
  // by a new one: its prepared statements are prepared again on first use.
  if (c && (c->broken || PQstatus(c->pg) != CONNECTION_OK)) {
    delete c;
    c = nullptr;
  }
  if (!c) c = connect(why);
  if (!c) {
    std::lock_guard lk(mu_);
    --open_;
    cv_.notify_one();
    why = "cannot connect to " + redacted_ + ": " + why;
  }
  return c;
}

void PostgresStore::give(Conn* c) {
  // A session left inside a transaction (a bug, or a failed COMMIT) is not reused as it is.
  if (!c->broken && PQtransactionStatus(c->pg) != PQTRANS_IDLE) {
    PGresult* r = PQexec(c->pg, "ROLLBACK");
    PQclear(r);
    if (PQtransactionStatus(c->pg) != PQTRANS_IDLE) c->broken = true;
  }
  std::lock_guard lk(mu_);
  free_.push_back(c);
  cv_.notify_one();
}

void PostgresStore::set_error(const std::string& why) {
  std::lock_guard lk(emu_);
  last_error_ = why;
}

std::string PostgresStore::last_error() {
  std::lock_guard lk(emu_);
  return last_error_;
}

/// Runs one statement on a pooled connection; records its outcome (last_code, last_error).
Out PostgresStore::run(const char* sql, const std::vector<Param>& params) {
  Out o;
  {
    PgCall c(*this);
    o = c.exec(sql, params);
  }
  if (!o.ok && o.code == kStoreUnavailable) {
    // The other idle sessions are most likely gone too (a restart): drop them,
    // so the calls after the outage connect afresh instead of failing once each.
    drop_idle();
    // A read, or a statement the server never ran, is run once more on a new session.
    if (o.terminated || std::strncmp(sql, "SELECT", 6) == 0) {
      PgCall c(*this);
      o = c.exec(sql, params);
    }
  }
  note(o);
  return o;
}

void PostgresStore::drop_idle() {
  std::vector<Conn*> idle;
  {
    std::lock_guard lk(mu_);
    idle.swap(free_);
    open_ -= static_cast<int>(idle.size());
    cv_.notify_all();
  }
  for (Conn* c : idle) delete c;
}

void PostgresStore::note(const Out& o) {
  set_code(o.ok ? kStoreOk : o.code);
  if (!o.ok) set_error(o.error);
}

// ---- runs ----

namespace {
constexpr const char* kInsertRun =
    "INSERT INTO runs (id, request_id, state, scenario, scenario_name, create_time_ns, owner, robot_kind, joint_count, "
    "sweep_id, sweep_point, sweep_solver) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12) "
    "RETURNING seq, version";
std::vector<Param> run_params(const RunRecord& r) {
  return {B(r.id),           NullOr(r.request_id), I(static_cast<int>(r.state)), B(r.scenario),
          B(r.scenario_name), I(r.create_time_ns),  B(r.owner),                   B(r.robot_kind),
          I(r.joint_count),   B(r.sweep_id),        I(r.sweep_point),             I(r.sweep_solver)};
}
}  // namespace

bool PostgresStore::insert(RunRecord& r, std::string& error, int& code) {
  Out o = run(kInsertRun, run_params(r));
  code = o.ok ? kStoreOk : o.code;
  error = o.error;
  if (!o.ok) return false;
  r.seq = o.res.i64(0, 0);
  r.version = o.res.i64(0, 1);
  return true;
}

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
  // One chunk per query, so a slow reader never holds a connection.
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

// ---- leases ----

namespace {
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

bool PostgresStore::integrity_check(std::string& detail) {
  Out o = run("SELECT coalesce(max(version), 0)::bigint FROM capture_schema", {});
  if (!o.ok) {
    detail = o.error;
    return false;
  }
  const std::int64_t v = o.res.i64(0, 0);
  detail = v == kSchemaVersion ? "ok" : "schema version " + std::to_string(v) + ", expected " + std::to_string(kSchemaVersion);
  return v == kSchemaVersion;
}

}  // namespace capture::server
