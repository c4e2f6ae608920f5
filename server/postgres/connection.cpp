// The PostgreSQL store's connections: a pool of libpq sessions, each taken
// by one call at a time, a broken one replaced when it is next taken; every
// statement's outcome goes to last_code() / last_error().
#include "server/store_postgres.h"

#include "server/postgres/sql.h"

namespace capture::server {

using namespace pg;

std::string PostgresStore::scrub(std::string msg) const {
  if (password_.size() >= 1)
    for (std::size_t p = 0; (p = msg.find(password_, p)) != std::string::npos;) msg.replace(p, password_.size(), "***");
  return msg;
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

}  // namespace capture::server
