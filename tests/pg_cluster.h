// A throw-away PostgreSQL cluster for tests: initdb into a
// temporary folder, postgres on 127.0.0.1 at a free port (its socket in that
// folder too), a database per test, stopped and removed by the destructor,
// even when a test fails. As root, the server runs as the `postgres` user the
// Debian package creates (or `capture-pg`, created with useradd if neither
// exists): initdb and postgres refuse to run as root. The server also dies
// with the thread that started it (PR_SET_PDEATHSIG), so a crashed test
// leaves no cluster behind.
//
//   PgCluster pg;
//   if (!PgCluster::available(why)) GTEST_SKIP() << why;
//   ASSERT_TRUE(pg.start(err)) << err;
//   std::string uri = pg.create_database("t1", err);  // postgresql://postgres@127.0.0.1:PORT/t1?sslmode=disable
//   pg.stop(); pg.start(err);                          // a restart: same folder, port and URI
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace capture::testing {

class PgCluster {
 public:
  struct Options {
    bool fsync = false;       ///< off for unit tests (speed); on for measurements
    int max_connections = 100;
    /// TLS: a PEM certificate and key (copied into the cluster's folder); "" : ssl off.
    std::string ssl_cert, ssl_key;
  };
  PgCluster() : PgCluster(Options{}) {}
  explicit PgCluster(Options o) : opt_(o) {}
  ~PgCluster();
  PgCluster(const PgCluster&) = delete;
  PgCluster& operator=(const PgCluster&) = delete;

  /// The directory of initdb/postgres: $CAPTURE_PG_BIN, else /usr/lib/postgresql/15/bin.
  static std::string bin_dir();
  /// The binaries are there (else `why` says what is missing).
  static bool available(std::string& why);

  /// initdb (the first time) and start the server; waits until it accepts connections.
  bool start(std::string& error);
  /// Fast shutdown (SIGINT), waits for it to end (SIGKILL after 20 s).
  void stop();
  bool running() const { return pid_ > 0; }
  /// CREATE DATABASE `name` (if absent); its URI, or "" with `error`.
  std::string create_database(const std::string& name, std::string& error);
  /// postgresql://postgres@127.0.0.1:PORT/<db>?sslmode=disable
  std::string uri(const std::string& db) const;
  int port() const { return port_; }
  const std::string& dir() const { return dir_; }
  /// The server's log (for failure messages).
  std::string log_tail(std::size_t bytes = 4000) const;

 private:
  /// Runs argv as the cluster's user; its exit status.
  int run_as(const std::vector<std::string>& argv, const std::string& log);
  bool make_dir(std::string& error);
  Options opt_;
  std::string dir_, data_, log_;
  int port_ = 0;
  pid_t pid_ = -1;
  uid_t uid_ = 0;
  gid_t gid_ = 0;
  bool inited_ = false;
};

}  // namespace capture::testing
