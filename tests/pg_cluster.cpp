#include "tests/pg_cluster.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <libpq-fe.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

namespace capture::testing {
namespace fs = std::filesystem;
namespace {

int free_port() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t n = sizeof a;
  int port = 0;
  if (::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &n) == 0)
    port = ntohs(a.sin_port);
  ::close(s);
  return port;
}

/// The unprivileged user the cluster runs as when we are root.
bool cluster_user(uid_t& uid, gid_t& gid, std::string& error) {
  if (::geteuid() != 0) {
    uid = ::geteuid();
    gid = ::getegid();
    return true;
  }
  for (int pass = 0; pass < 2; ++pass) {
    for (const char* name : {"postgres", "capture-pg"})
      if (const passwd* pw = ::getpwnam(name)) {
        uid = pw->pw_uid;
        gid = pw->pw_gid;
        return true;
      }
    if (pass == 0 && std::system("useradd --system --no-create-home --shell /usr/sbin/nologin capture-pg >/dev/null 2>&1") != 0)
      break;
  }
  error = "running as root, and neither user postgres nor capture-pg exists (useradd failed)";
  return false;
}

}  // namespace

std::string PgCluster::bin_dir() {
  const char* e = std::getenv("CAPTURE_PG_BIN");
  return e && *e ? e : "/usr/lib/postgresql/15/bin";
}

bool PgCluster::available(std::string& why) {
  for (const char* b : {"initdb", "postgres"})
    if (::access((bin_dir() + "/" + b).c_str(), X_OK) != 0) {
      why = "PostgreSQL binaries not found: " + bin_dir() + "/" + b +
            " (install the postgresql package: scripts/deps.sh; or set CAPTURE_PG_BIN)";
      return false;
    }
  return true;
}

PgCluster::~PgCluster() {
  stop();
  if (!dir_.empty()) {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
}

bool PgCluster::make_dir(std::string& error) {
  if (!cluster_user(uid_, gid_, error)) return false;
  std::string tmpl = (fs::temp_directory_path() / "capture-pg-XXXXXX").string();
  if (!::mkdtemp(tmpl.data())) {
    error = "mkdtemp failed";
    return false;
  }
  dir_ = tmpl;
  data_ = dir_ + "/data";
  log_ = dir_ + "/postgres.log";
  if (::chown(dir_.c_str(), uid_, gid_) != 0 && ::geteuid() == 0) {
    error = "cannot chown " + dir_;
    return false;
  }
  return true;
}

int PgCluster::run_as(const std::vector<std::string>& argv, const std::string& log) {
  // Everything the child needs is made before fork: it only calls async-signal-safe functions.
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const bool drop = ::geteuid() == 0;
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    if (drop && (::setgid(gid_) != 0 || ::setuid(uid_) != 0)) ::_exit(126);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  int st = 0;
  ::waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128;
}

bool PgCluster::start(std::string& error) {
  if (pid_ > 0) return true;
  if (dir_.empty() && !make_dir(error)) return false;
  if (!inited_) {
    const int rc = run_as({bin_dir() + "/initdb", "-D", data_, "-A", "trust", "-U", "postgres", "-E", "UTF8",
                           "--locale=C", "--no-sync"},
                          dir_ + "/initdb.log");
    if (rc != 0) {
      std::ifstream in(dir_ + "/initdb.log");
      std::stringstream ss;
      ss << in.rdbuf();
      error = "initdb failed (" + std::to_string(rc) + "): " + ss.str();
      return false;
    }
    inited_ = true;
    if (!opt_.ssl_cert.empty()) {
      // postgres wants its key private to its user.
      std::error_code ec;
      fs::copy_file(opt_.ssl_cert, data_ + "/server.crt", fs::copy_options::overwrite_existing, ec);
      if (!ec) fs::copy_file(opt_.ssl_key, data_ + "/server.key", fs::copy_options::overwrite_existing, ec);
      if (ec || ::chmod((data_ + "/server.key").c_str(), 0600) != 0 ||
          (::geteuid() == 0 && (::chown((data_ + "/server.crt").c_str(), uid_, gid_) != 0 ||
                                ::chown((data_ + "/server.key").c_str(), uid_, gid_) != 0))) {
        error = "cannot install the TLS certificate: " + ec.message();
        return false;
      }
    }
  }
  for (int attempt = 0; attempt < 3; ++attempt) {
    if (port_ == 0 || attempt > 0) port_ = free_port();
    const pid_t parent = ::getpid();
    const std::string port = std::to_string(port_), maxc = "max_connections=" + std::to_string(opt_.max_connections);
    const std::string fsync = std::string("fsync=") + (opt_.fsync ? "on" : "off");
    const std::string postgres = bin_dir() + "/postgres";
    const bool drop = ::geteuid() == 0;
    const char* ssl = opt_.ssl_cert.empty() ? "ssl=off" : "ssl=on";  // server.crt / server.key in the data folder
    const pid_t pid = ::fork();
    if (pid == 0) {  // async-signal-safe calls only from here on
      const int fd = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      if (drop && (::setgid(gid_) != 0 || ::setuid(uid_) != 0)) ::_exit(126);
      ::prctl(PR_SET_PDEATHSIG, SIGINT);  // after setuid (a credential change clears it)
      if (::getppid() != parent) ::_exit(0);
      ::execl(postgres.c_str(), postgres.c_str(), "-D", data_.c_str(), "-p", port.c_str(), "-k", dir_.c_str(), "-c",
              "listen_addresses=127.0.0.1", "-c", maxc.c_str(), "-c", fsync.c_str(), "-c",
              opt_.fsync ? "synchronous_commit=on" : "synchronous_commit=off", "-c",
              opt_.fsync ? "full_page_writes=on" : "full_page_writes=off", "-c", "log_min_messages=warning", "-c",
              "shared_buffers=32MB", "-c", ssl, static_cast<char*>(nullptr));
      ::_exit(127);
    }
    pid_ = pid;
    const std::string ping = "host=127.0.0.1 port=" + std::to_string(port_) + " user=postgres dbname=postgres connect_timeout=2";
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < deadline) {
      if (PQping(ping.c_str()) == PQPING_OK) return true;
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {  // exited: the port was taken, or a real failure
        pid_ = -1;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (pid_ > 0) {
      stop();
      break;
    }
  }
  error = "postgres did not start: " + log_tail();
  return false;
}

void PgCluster::stop() {
  if (pid_ <= 0) return;
  ::kill(pid_, SIGINT);  // fast shutdown: roll back sessions, checkpoint, exit
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  int st = 0;
  while (::waitpid(pid_, &st, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, &st, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  pid_ = -1;
}

std::string PgCluster::uri(const std::string& db) const {
  return "postgresql://postgres@127.0.0.1:" + std::to_string(port_) + "/" + db + "?sslmode=disable";
}

std::string PgCluster::create_database(const std::string& name, std::string& error) {
  PGconn* c = PQconnectdb(uri("postgres").c_str());
  if (PQstatus(c) != CONNECTION_OK) {
    error = std::string("connect: ") + PQerrorMessage(c);
    PQfinish(c);
    return "";
  }
  PGresult* exists = PQexecParams(c, "SELECT 1 FROM pg_database WHERE datname = $1", 1, nullptr,
                                  std::vector<const char*>{name.c_str()}.data(), nullptr, nullptr, 0);
  const bool have = PQresultStatus(exists) == PGRES_TUPLES_OK && PQntuples(exists) == 1;
  PQclear(exists);
  if (!have) {
    char* quoted = PQescapeIdentifier(c, name.c_str(), name.size());
    PGresult* r = PQexec(c, ("CREATE DATABASE " + std::string(quoted)).c_str());
    PQfreemem(quoted);
    const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
    if (!ok) error = std::string("CREATE DATABASE: ") + PQerrorMessage(c);
    PQclear(r);
    if (!ok) {
      PQfinish(c);
      return "";
    }
  }
  PQfinish(c);
  return uri(name);
}

std::string PgCluster::log_tail(std::size_t bytes) const {
  std::ifstream in(log_);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  return s.size() > bytes ? s.substr(s.size() - bytes) : s;
}

}  // namespace capture::testing
