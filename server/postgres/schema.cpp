// The PostgreSQL store's schema: open() checks the URI (no password in it),
// connects, and applies the missing migrations in one transaction under an
// advisory lock, so replicas starting together migrate once.
#include "server/store_postgres.h"

#include <fstream>

#include "server/postgres/sql.h"

namespace capture::server {

using namespace pg;

namespace {

/// pg_advisory_xact_lock key of the schema migrations ("capture" in ASCII).
constexpr const char* kMigrationLock = "SELECT pg_advisory_xact_lock(27991702373741157)";

/// Migration n (index n-1): applied in order, each in the transaction that records it.
constexpr const char* kMigrations[] = {
    // 1: the tables of the SQLite store plus leases and change versions.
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

}  // namespace

static_assert(sizeof(kMigrations) / sizeof(kMigrations[0]) == PostgresStore::kSchemaVersion);

std::unique_ptr<PostgresStore> PostgresStore::open(const StoreOptions& o, std::string& error) {
  std::unique_ptr<PostgresStore> s(new PostgresStore);
  s->opt_ = o;
  s->redacted_ = redact_uri(o.uri);
  // Credentials never on the command line: a password in the URI is refused.
  char* perr = nullptr;
  PQconninfoOption* opts = PQconninfoParse(o.uri.c_str(), &perr);
  if (!opts) {
    error = "--store " + s->redacted_ + ": not a valid PostgreSQL URI" + (perr ? ": " + redact_uri_parse_error(trim(perr)) : "");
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
