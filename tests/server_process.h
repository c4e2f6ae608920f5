// Starts the real capture-server binary on loopback for a test, with its own
// data dir and DDS domain, and stops it by PID (SIGTERM, or SIGKILL to
// simulate a crash).
#pragma once

#include <grpcpp/grpcpp.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "capture/v1/service.grpc.pb.h"
#include "scenario/scenario_io.h"

extern char** environ;

namespace capture::test {

class ServerProcess {
 public:
  /// data_dir is kept across restarts; extra: more flags.
  ServerProcess(std::string data_dir, int dds_domain, std::vector<std::string> extra = {})
      : data_dir_(std::move(data_dir)), domain_(dds_domain), extra_(std::move(extra)) {}
  ~ServerProcess() { stop(SIGKILL); }

  /// Starts and waits until it serves (plaintext: connects; TLS: the port file only).
  /// Returns false on timeout.
  bool start(bool plaintext = true) {
    const std::string port_file = data_dir_ + "/port";
    std::filesystem::create_directories(data_dir_);
    std::filesystem::remove(port_file);
    std::vector<std::string> args = {CAPTURE_SERVER_BIN, "--listen", "127.0.0.1:0", "--data-dir", data_dir_,
                                     "--port-file", port_file, "--dds-domain", std::to_string(domain_),
                                     "--log-level", "warn"};
    args.insert(args.end(), extra_.begin(), extra_.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return false;
    for (int i = 0; i < 500; ++i) {
      std::ifstream f(port_file);
      if (f >> address_) {
        channel_ = grpc::CreateChannel(address_, grpc::InsecureChannelCredentials());
        stub_ = v1::CaptureService::NewStub(channel_);
        if (!plaintext) return true;
        return channel_->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(5));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }

  /// SIGTERM (graceful) or SIGKILL (crash); waits for the exit.
  int stop(int sig = SIGTERM) {
    if (pid_ <= 0) return -1;
    kill(pid_, sig);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return status;
  }

  /// Waits up to `seconds` for the process to exit by itself (after a signal
  /// sent elsewhere); true with its wait status, false if it is still alive.
  bool wait_exit(double seconds, int& status) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (pid_ > 0) {
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return true;
      }
      if (std::chrono::steady_clock::now() >= until) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }

  v1::CaptureService::Stub& stub() { return *stub_; }
  std::shared_ptr<grpc::Channel> channel() { return channel_; }
  const std::string& address() const { return address_; }
  int domain() const { return domain_; }
  pid_t pid() const { return pid_; }

 private:
  std::string data_dir_;
  int domain_;
  std::vector<std::string> extra_;
  pid_t pid_ = -1;
  std::string address_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::CaptureService::Stub> stub_;
};

inline std::unique_ptr<grpc::ClientContext> deadline_ctx(double seconds = 10) {
  auto c = std::make_unique<grpc::ClientContext>();
  c->set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(static_cast<long>(seconds * 1000)));
  return c;
}

/// What capture-sim writes for the same scenario, in process: trajectory.csv and summary.json.
inline std::pair<std::string, std::string> local_result(const v1::Scenario& msg) {
  const Scenario sc = io::to_core(msg);
  char* buf = nullptr;
  std::size_t len = 0;
  std::FILE* f = open_memstream(&buf, &len);
  Simulator sim(sc);
  io::CsvSink sink(f, sc.model.n());
  const Summary& s = sim.run(sink);
  std::fclose(f);
  std::string csv(buf, len);
  std::free(buf);
  return {csv, io::summary_json(io::to_proto(s, sc))};
}

#ifdef CAPTURE_SOURCE_DIR
/// The paper's free-shape case, short (`duration` [s] simulated) and paced at `rtf` (fault tests).
inline v1::Scenario short_paced_scenario(double duration, double rtf) {
  std::string text, err;
  v1::Scenario sc;
  io::FieldError fe;
  if (!io::read_file(std::string(CAPTURE_SOURCE_DIR) + "/scenarios/paper_t1_45deg_free_shape_lse.json", text, err) ||
      !io::parse_scenario_json(text, sc, fe))
    return sc;  // empty: the caller's checks fail on it
  sc.mutable_sim()->set_duration(duration);
  sc.mutable_sim()->set_realtime_factor(rtf);
  return sc;
}
#endif

/// A fresh temporary folder for one test.
inline std::string temp_dir(const std::string& name) {
  auto p = std::filesystem::temp_directory_path() / ("capture_test_" + name + "_" + std::to_string(getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

}  // namespace capture::test
