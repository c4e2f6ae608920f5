// What the PostgreSQL store's pieces share: statement parameters and
// binary results, the run row's columns, and one call's pooled connection
// (server/store_postgres.h is the store itself).
#pragma once

#include <endian.h>
#include <libpq-fe.h>

#include <cstring>
#include <functional>
#include <string>
#include <string_view>
#include <unordered_set>
#include <utility>
#include <vector>

#include "server/store_postgres.h"

namespace capture::server {
namespace pg {

#define RUN_COLUMNS                                                                                                   \
  "id, seq, request_id, state, scenario, scenario_name, create_time_ns, start_time_ns, end_time_ns, failure, summary, " \
  "attempts, sim_time, owner, robot_kind, joint_count, sweep_id, sweep_point, sweep_solver, epoch, lease_owner, "      \
  "lease_expiry_ns, version, cancel_requested"

/// One statement parameter: bytes sent in binary format (text, bytea), or a number in text format.
struct Param {
  std::string v;
  bool binary = false;
  bool null = false;
};
inline Param B(const std::string& s) { return {s, true, false}; }
inline Param I(std::int64_t x) { return {std::to_string(x), false, false}; }
inline Param D(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return {buf, false, false};
}
inline Param NullOr(const std::string& s) { return {s, true, s.empty()}; }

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

/// Row `i` of a result that selected RUN_COLUMNS.
RunRecord run_row(const Res& r, int i);
/// Every row of a statement that selected RUN_COLUMNS (none if it failed).
std::vector<RunRecord> run_rows(const Out& o);

/// A new run's INSERT (RETURNING seq, version) and its parameters.
extern const char* const kInsertRun;
std::vector<Param> run_params(const RunRecord& r);

/// `s` without the line ends and spaces libpq leaves at the end of its messages.
inline std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace pg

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
  pg::Out unavailable() const {
    pg::Out o;
    o.code = kStoreUnavailable;
    o.error = "the database is unavailable: " + why_;
    return o;
  }
  bool connected() const { return c_ != nullptr; }

  pg::Out exec(const char* sql, const std::vector<pg::Param>& params) {
    if (!c_) return unavailable();
    std::string name = std::to_string(std::hash<std::string_view>{}(sql));
    name.insert(name.begin(), 'c');
    if (!c_->prepared.count(name)) {
      pg::Res p(PQprepare(c_->pg, name.c_str(), sql, static_cast<int>(params.size()), nullptr));
      if (PQresultStatus(p.get()) != PGRES_COMMAND_OK) return fail(p.get());
      c_->prepared.insert(name);
    }
    std::vector<const char*> values;
    std::vector<int> lengths, formats;
    for (const pg::Param& p : params) {
      values.push_back(p.null ? nullptr : p.v.data());
      lengths.push_back(static_cast<int>(p.v.size()));
      formats.push_back(p.binary ? 1 : 0);
    }
    pg::Res r(PQexecPrepared(c_->pg, name.c_str(), static_cast<int>(params.size()), values.data(), lengths.data(),
                         formats.data(), 1));
    const auto st = PQresultStatus(r.get());
    if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) return fail(r.get());
    pg::Out o;
    o.ok = true;
    o.res = std::move(r);
    return o;
  }
  /// A statement without parameters or results (BEGIN, COMMIT, SET ...).
  pg::Out simple(const char* sql) {
    if (!c_) return unavailable();
    pg::Res r(PQexec(c_->pg, sql));
    const auto st = PQresultStatus(r.get());
    if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) return fail(r.get());
    pg::Out o;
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
  pg::Out fail(PGresult* r) {
    pg::Out o;
    o.error = s_.scrub(pg::trim(PQerrorMessage(c_->pg)));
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

}  // namespace capture::server
