// capturectl: a thin client of capture-server.
//
//   capturectl [--server HOST:PORT] submit FILE [--watch [--grpc]] [--request-id K]
//   capturectl validate FILE | status ID | list [--state S] | cancel ID | wait ID
//   capturectl watch ID [--grpc]      live lines over DDS (or the WatchRun stream)
//   capturectl fetch ID --out DIR     trajectory.csv + summary.json, as capture-sim writes them (all or
//                                     none: a failed fetch changes nothing; no symbolic link is followed)
//                     [--mcap FILE]   and the run as an MCAP file of ROS 2 messages (ros2/run_mcap.h)
//   capturectl health                 grpc.health.v1 check (exit 0 when SERVING)
//   capturectl sweep submit FILE [--watch] [--request-id K]   a campaign: its samples run as runs
//   capturectl sweep watch ID | get ID [--out DIR] | list | cancel ID
//                                     get --out: statistics.json, sweep.csv and sweep.json, as capture-sim sweep writes them
//
// Exit status: 0 ok (wait/watch: the run is DONE); 1 error or invalid input;
// 2 the run FAILED; 3 it was CANCELLED; 4 the server is unreachable / not serving.
#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <random>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <iostream>
#include <thread>

#include "capture/v1/service.grpc.pb.h"
#include "dds/live.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "map.h"
#include "plot.h"
#include "ros2/run_mcap.h"
#include "scenario/scenario_io.h"
#include "scenario/statistics.h"
#include "scenario/sweep.h"

using namespace capture;
namespace fs = std::filesystem;

namespace {

struct Options {
  std::string token, tls_ca, tls_cert, tls_key;
  std::string server = "127.0.0.1:50051";
  double timeout = 10.0;  ///< [s] deadline of unary calls
  int dds_domain = 0;
  std::string dds_config;
};

std::string run_name(const std::string& id) { return id.rfind("runs/", 0) == 0 ? id : "runs/" + id; }

const char* state_name(v1::Run::State s) { return v1::Run::State_Name(s).c_str(); }

int exit_for(v1::Run::State s) {
  return s == v1::Run::DONE ? 0 : s == v1::Run::FAILED ? 2 : s == v1::Run::CANCELLED ? 3 : 1;
}

bool terminal(v1::Run::State s) { return s == v1::Run::DONE || s == v1::Run::FAILED || s == v1::Run::CANCELLED; }

class Client {
 public:
  explicit Client(const Options& o) : o_(o) {
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(4 << 20);
    args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 20000);
    args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 10000);
    std::shared_ptr<grpc::ChannelCredentials> creds = grpc::InsecureChannelCredentials();
    if (!o.tls_ca.empty()) {
      auto pem = [](const std::string& p) {
        std::ifstream f(p);
        std::stringstream ss;
        ss << f.rdbuf();
        return ss.str();
      };
      grpc::SslCredentialsOptions so;
      so.pem_root_certs = pem(o.tls_ca);
      if (!o.tls_cert.empty()) {
        so.pem_cert_chain = pem(o.tls_cert);
        so.pem_private_key = pem(o.tls_key);
      }
      creds = grpc::SslCredentials(so);
    }
    channel_ = grpc::CreateCustomChannel(o.server, creds, args);
    stub_ = v1::CaptureService::NewStub(channel_);
  }
  std::unique_ptr<grpc::ClientContext> ctx(double timeout = -1) const {
    auto c = std::make_unique<grpc::ClientContext>();
    const double t = timeout < 0 ? o_.timeout : timeout;
    if (t > 0) c->set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(static_cast<long>(t * 1000)));
    if (!o_.token.empty()) c->AddMetadata("authorization", "Bearer " + o_.token);
    return c;
  }
  v1::CaptureService::Stub& stub() { return *stub_; }
  std::shared_ptr<grpc::Channel> channel() { return channel_; }
  const Options& options() const { return o_; }

 private:
  Options o_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::CaptureService::Stub> stub_;
};

int fail(const grpc::Status& st) {
  std::cerr << "capturectl: " << (st.error_code() == grpc::StatusCode::UNAVAILABLE ? "UNAVAILABLE" : "error") << " ("
            << st.error_code() << "): " << io::escape_control(st.error_message()) << "\n";
  return st.error_code() == grpc::StatusCode::UNAVAILABLE || st.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED ? 4 : 1;
}

/// Reads a scenario file; robot.urdf_file is inlined (the scenario's folder,
/// then the robot library: $CAPTURE_ROBOTS or the shipped robots/), since the
/// server takes URDF text only. --robots: the library (empty: the default).
std::string g_robots;
bool load_scenario(const std::string& file, v1::Scenario& sc) {
  std::string err;
  if (!io::load_scenario_file(file, sc, err)) {
    std::cerr << "capturectl: " << io::escape_control(err) << "\n";
    return false;
  }
  if (io::FieldError fe; !io::resolve_urdf_file(sc, std::filesystem::path(file).parent_path().string(), io::robots_dir(g_robots), fe)) {
    std::cerr << "capturectl: " << file << ": " << io::escape_control(fe.to_string()) << "\n";
    return false;
  }
  return true;
}

// Text from the server (names, reasons, messages) is printed escaped: no
// control character of it reaches the terminal.
void print_run(const v1::Run& r) {
  std::printf("%s %s progress=%.1f%% sim_time=%.3f s attempts=%d %s", io::escape_control(r.name()).c_str(),
              state_name(r.state()), 100 * r.progress(), r.sim_time(), r.attempts(),
              io::escape_control(r.scenario_name()).c_str());
  if (r.robot_kind() == "urdf") std::printf(" robot=urdf joints=%d", r.joint_count());  // a spatial run
  if (r.has_summary() && r.state() == v1::Run::DONE)
    std::printf(" captured=%s t_capture=%.4g max|T|=%.3g%s", r.summary().captured() ? "yes" : "no", r.summary().capture_time(),
                r.summary().max_abs_reaction_torque(),
                r.summary().held() ? " held" : r.summary().capture_lost_time() > 0 ? " capture_lost" : "");
  if (!r.failure_reason().empty()) std::printf(" reason: %s", io::escape_control(r.failure_reason()).c_str());
  std::printf("\n");
}

/// A call that names one run and answers with it (GetRun, CancelRun): prints the run.
template <class Request>
int print_run_call(Client& c, const std::string& id,
                   grpc::Status (v1::CaptureService::Stub::*call)(grpc::ClientContext*, const Request&, v1::Run*)) {
  Request req;
  req.set_name(run_name(id));
  v1::Run r;
  auto ctx = c.ctx();
  const grpc::Status st = (c.stub().*call)(ctx.get(), req, &r);
  if (!st.ok()) return fail(st);
  print_run(r);
  return 0;
}

void print_sample_line(double t, const char* phase, double err_pos, double err_vel, double torque) {
  std::printf("t=%8.3f s  %-8s  err_pos=%.4e m  err_vel=%.4e m/s  reaction_torque=%+.3e N m\n", t, phase, err_pos, err_vel,
              torque);
  std::fflush(stdout);
}

/// A spatial run's line: |reaction moment| (3-D) and the POSE orientation error.
void print_spatial_line(double t, const char* phase, double err_pos, double err_vel, const double* moment, double err_rot) {
  std::printf("t=%8.3f s  %-8s  err_pos=%.4e m  err_vel=%.4e m/s  |reaction_moment|=%.3e N m  err_rot=%.3e rad\n", t, phase,
              err_pos, err_vel, std::sqrt(moment[0] * moment[0] + moment[1] * moment[1] + moment[2] * moment[2]), err_rot);
  std::fflush(stdout);
}

int cmd_wait(Client& c, const std::string& id, double timeout) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout > 0 ? timeout : 1e9);
  for (;;) {
    v1::GetRunRequest req;
    req.set_name(run_name(id));
    v1::Run r;
    auto ctx = c.ctx();
    const grpc::Status st = c.stub().GetRun(ctx.get(), req, &r);
    if (!st.ok()) return fail(st);
    if (terminal(r.state())) {
      print_run(r);
      return exit_for(r.state());
    }
    if (std::chrono::steady_clock::now() > deadline) {
      std::cerr << "capturectl: timed out waiting for " << r.name() << " (" << state_name(r.state()) << ")\n";
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

int watch_grpc(Client& c, const std::string& id) {
  v1::WatchRunRequest req;
  req.set_name(run_name(id));
  auto ctx = c.ctx(0);  // no deadline: a watch lasts as long as the run
  auto reader = c.stub().WatchRun(ctx.get(), req);
  v1::WatchRunResponse msg;
  v1::Run::State last = v1::Run::STATE_UNSPECIFIED;
  while (reader->Read(&msg)) {
    if (msg.has_sample() && msg.sample().has_spatial()) {  // a spatial run's sample, |T| of the 3-vector
      const auto& s = msg.sample();
      const auto& m = s.spatial().reaction_moment();
      const double moment[3] = {m.size() > 0 ? m[0] : 0.0, m.size() > 1 ? m[1] : 0.0, m.size() > 2 ? m[2] : 0.0};
      print_spatial_line(s.t(), v1::StateSample::Phase_Name(s.phase()).c_str(), s.err_pos(), s.err_vel(), moment,
                         s.spatial().err_rot());
    } else if (msg.has_sample()) {
      const auto& s = msg.sample();
      print_sample_line(s.t(), v1::StateSample::Phase_Name(s.phase()).c_str(), s.err_pos(), s.err_vel(),
                        s.reaction_size() ? s.reaction(0) : 0.0);
    } else {
      const auto& u = msg.update();
      last = u.state();
      std::printf("event %s: %s t=%.3f s%s%s\n", state_name(u.state()), io::escape_control(u.event().kind()).c_str(),
                  u.event().t(), u.failure().empty() ? "" : " reason: ", io::escape_control(u.failure()).c_str());
      std::fflush(stdout);
    }
  }
  const grpc::Status st = reader->Finish();
  if (!st.ok()) return fail(st);
  return exit_for(last);
}

const char* phase_name(capture_v1_Phase p) {
  switch (p) {
    case capture_v1_APPROACH: return "APPROACH";
    case capture_v1_HOLD: return "HOLD";
    case capture_v1_CAPTURED: return "CAPTURED";
    default: return "?";
  }
}

v1::Run::State from_dds(capture_v1_RunStateKind k) { return static_cast<v1::Run::State>(static_cast<int>(k)); }

int watch_dds(Client& c, const std::string& id_or_name) {
  const std::string name = run_name(id_or_name);
  const std::string id = name.substr(5);
  // The run must exist; if it has already ended, say so from the server.
  v1::GetRunRequest greq;
  greq.set_name(name);
  v1::Run run;
  auto ctx = c.ctx();
  grpc::Status st = c.stub().GetRun(ctx.get(), greq, &run);
  if (!st.ok()) return fail(st);
  std::string err, cfg;
  if (!c.options().dds_config.empty() && (cfg = dds::read_config(c.options().dds_config, err)).empty()) {
    std::cerr << "capturectl: " << err << "\n";
    return 1;
  }
  auto p = dds::Participant::create(c.options().dds_domain, cfg, err);
  if (!p) {
    std::cerr << "capturectl: DDS: " << err << "\n";
    return 1;
  }
  const dds_entity_t states = p->make_state_reader({}, 256);
  const dds_entity_t events = p->make_event_reader();
  constexpr int kMax = 64;
  void* buf[kMax];
  dds_sample_info_t info[kMax];
  auto last_seen = std::chrono::steady_clock::now();
  for (;;) {
    bool got = false;
    for (auto& b : buf) b = nullptr;
    int n = dds_take(states, buf, info, kMax, kMax);
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      const auto* s = static_cast<const capture_v1_RunState*>(buf[i]);
      if (id != s->run_id) continue;
      got = true;
      if (s->spatial) print_spatial_line(s->t, phase_name(s->phase), s->err_pos, s->err_vel, s->reaction_moment, s->err_rot);
      else print_sample_line(s->t, phase_name(s->phase), s->err_pos, s->err_vel, s->reaction[0]);
    }
    if (n > 0) dds_return_loan(states, buf, n);
    for (auto& b : buf) b = nullptr;
    n = dds_take(events, buf, info, kMax, kMax);
    int rc = -1;
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      const auto* e = static_cast<const capture_v1_RunEvent*>(buf[i]);
      if (id != e->run_id) continue;
      got = true;
      const v1::Run::State s = from_dds(e->state);
      std::printf("event %s: %s t=%.3f s%s%s\n", state_name(s), io::escape_control(e->kind).c_str(), e->t,
                  e->failure[0] ? " reason: " : "", io::escape_control(e->failure).c_str());
      std::fflush(stdout);
      if (terminal(s)) rc = exit_for(s);
    }
    if (n > 0) dds_return_loan(events, buf, n);
    if (rc >= 0) return rc;
    if (got) last_seen = std::chrono::steady_clock::now();
    if (std::chrono::steady_clock::now() - last_seen > std::chrono::seconds(5)) {
      // Nothing heard for a while: ask the server where the run stands.
      auto c2 = c.ctx();
      st = c.stub().GetRun(c2.get(), greq, &run);
      if (!st.ok()) return fail(st);
      if (terminal(run.state())) {
        print_run(run);
        return exit_for(run.state());
      }
      last_seen = std::chrono::steady_clock::now();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

/// A file written beside its final name in an open folder and renamed over it
/// only on commit(): a failed fetch leaves what was there untouched. Neither the
/// temporary file (O_EXCL) nor the rename follows a symbolic link.
class TempFile {
 public:
  TempFile(int dir_fd, std::string name) : dir_(dir_fd), name_(std::move(name)) {}
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  ~TempFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!tmp_.empty()) ::unlinkat(dir_, tmp_.c_str(), 0);
  }
  bool open(std::string& error) {
    for (int attempt = 0; attempt < 100 && fd_ < 0; ++attempt) {
      tmp_ = "." + name_ + "." + std::to_string(::getpid()) + "." + std::to_string(std::random_device{}()) + ".tmp";
      fd_ = ::openat(dir_, tmp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
      if (fd_ < 0 && errno != EEXIST) break;
    }
    if (fd_ >= 0) return true;
    error = "cannot create a temporary file for " + name_ + ": " + std::strerror(errno);
    tmp_.clear();
    return false;
  }
  bool write(const std::string& bytes) {
    for (std::size_t done = 0; done < bytes.size();) {
      const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return false;
      done += static_cast<std::size_t>(n);
    }
    return true;
  }
  /// Flushes and closes; false with `error` if the bytes did not reach the disk.
  bool close(std::string& error) {
    const bool ok = ::fsync(fd_) == 0;
    const bool closed = ::close(fd_) == 0;
    fd_ = -1;
    if (!ok || !closed) error = "cannot write " + name_ + ": " + std::strerror(errno);
    return ok && closed;
  }
  /// Renames the closed file over `name` (a symbolic link there is replaced, not followed).
  bool commit(std::string& error) {
    if (::renameat(dir_, tmp_.c_str(), dir_, name_.c_str()) != 0) {
      error = "cannot replace " + name_ + ": " + std::strerror(errno);
      return false;
    }
    tmp_.clear();
    return true;
  }

 private:
  int dir_;
  std::string name_, tmp_;
  int fd_ = -1;
};

/// The result folder, opened without following a symbolic link; created (and
/// `created` set) if absent. -1 with `error`.
int open_result_dir(const std::string& out, bool& created, std::string& error) {
  created = false;
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(out, ec))) {
    created = fs::create_directories(out, ec);
    if (ec) {
      error = "cannot create " + out + ": " + ec.message();
      return -1;
    }
  }
  const int fd = ::open(out.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0)
    error = errno == ELOOP || errno == ENOTDIR ? "--out " + out + " is not a folder (a symbolic link is not followed)"
                                               : "cannot open " + out + ": " + std::strerror(errno);
  return fd;
}

/// trajectory.csv, summary.json and scenario.json of a finished run, all or none:
/// each goes to a temporary file in the folder, renamed over the old one once the
/// whole result has arrived. Nothing is created or changed on failure.
int cmd_fetch(Client& c, const std::string& id, const std::string& out) {
  // The run first (an unknown run fails here, before anything is touched).
  v1::GetRunRequest greq;
  greq.set_name(run_name(id));
  v1::Run run;
  auto gctx = c.ctx();
  if (const grpc::Status st = c.stub().GetRun(gctx.get(), greq, &run); !st.ok()) return fail(st);
  if (!run.has_scenario()) {  // left out of an answer over the message limit (the server's log says so)
    std::cerr << "capturectl: " << run_name(id) << ": the server's answer holds no scenario (left out of a reply over "
              << "the message limit; see the server's log): nothing written\n";
    return 1;
  }
  v1::GetRunResultRequest req;
  req.set_name(run_name(id));
  auto ctx = c.ctx(600);
  auto reader = c.stub().GetRunResult(ctx.get(), req);
  v1::GetRunResultResponse msg;
  if (!reader->Read(&msg)) {  // an unfinished run: refused before any file exists
    const grpc::Status st = reader->Finish();
    if (!st.ok()) return fail(st);
    std::cerr << "capturectl: empty result for " << run_name(id) << ": nothing written\n";
    return 1;
  }

  std::string err;
  bool created = false;
  const int dir = open_result_dir(out, created, err);
  if (dir < 0) {
    ctx->TryCancel();
    reader->Finish();
    std::cerr << "capturectl: " << err << "\n";
    return 1;
  }
  int rc = 1;
  {
    TempFile csv(dir, "trajectory.csv"), summary_file(dir, "summary.json"), scenario_file(dir, "scenario.json");
    v1::RunSummary summary;
    bool have_summary = false, written = csv.open(err);
    do {
      if (msg.has_summary()) {
        summary = msg.summary();
        have_summary = true;
      } else if (written && !csv.write(msg.csv())) {
        written = false;
        err = std::string("cannot write trajectory.csv: ") + std::strerror(errno);
      }
    } while (written && reader->Read(&msg));
    if (!written) ctx->TryCancel();
    const grpc::Status st = reader->Finish();
    if (!written) {
      std::cerr << "capturectl: " << out << ": " << err << "\n";
    } else if (!st.ok()) {
      rc = fail(st);
    } else if (!have_summary) {
      std::cerr << "capturectl: incomplete result for " << run_name(id) << " (no summary): nothing written\n";
    } else if (!csv.close(err) || !summary_file.open(err) || !summary_file.write(io::summary_json(summary)) ||
               !summary_file.close(err) || !scenario_file.open(err) ||
               !scenario_file.write(io::message_json(run.scenario())) || !scenario_file.close(err) ||
               !scenario_file.commit(err) || !summary_file.commit(err) || !csv.commit(err)) {
      std::cerr << "capturectl: " << out << ": " << (err.empty() ? std::strerror(errno) : err) << "\n";
    } else {
      rc = 0;
    }
  }
  ::close(dir);
  if (rc != 0 && created) {
    std::error_code ec;
    fs::remove(out, ec);  // only if still empty
  } else if (rc == 0) {
    std::printf("%s: wrote %s and summary.json\n", run_name(id).c_str(), (fs::path(out) / "trajectory.csv").c_str());
  }
  return rc;
}

// ---------------------------------------------------------------- sweeps

std::string sweep_name(const std::string& id) { return id.rfind("sweeps/", 0) == 0 ? id : "sweeps/" + id; }

void print_sweep(const v1::SweepRun& s) {
  std::printf("%s %s progress=%.1f%% samples=%lld (points=%lld) queued=%lld running=%lld done=%lld failed=%lld "
              "cancelled=%lld %s%s\n",
              io::escape_control(s.name()).c_str(), state_name(s.state()), 100 * s.progress(),
              static_cast<long long>(s.samples()), static_cast<long long>(s.points()), static_cast<long long>(s.queued()),
              static_cast<long long>(s.running()), static_cast<long long>(s.done()), static_cast<long long>(s.failed()),
              static_cast<long long>(s.cancelled()), io::escape_control(s.sweep_name()).c_str(),
              s.cancel_requested() ? " (cancel requested)" : "");
  std::fflush(stdout);
}

bool sweep_ended(v1::Run::State s) { return s == v1::Run::DONE || s == v1::Run::CANCELLED; }

/// The statistics table of an ended sweep (the one capture-sim sweep prints).
void print_statistics(const v1::SweepRun& s) {
  if (!sweep_ended(s.state())) return;
  std::istringstream table(io::statistics_table(s.statistics()));
  for (std::string line; std::getline(table, line);) std::printf("%s\n", io::escape_control(line).c_str());  // line by line
}

/// Reads a sweep file as capture-sim does: base_file and robot.urdf_file are
/// inlined (the server reads no files), and the sweep is checked here first.
bool load_sweep(const std::string& file, v1::Sweep& sw) {
  std::string text, err;
  if (!io::read_file(file, text, err)) {
    std::cerr << "capturectl: " << io::escape_control(err) << "\n";
    return false;
  }
  io::FieldError fe;
  if (!io::parse_json_strict(text, sw, fe)) {
    std::cerr << "capturectl: " << file << ": invalid sweep JSON: " << io::escape_control(fe.to_string()) << "\n";
    return false;
  }
  if (sw.has_map()) {  // a map campaign: base_file and robot.urdf_file inlined, checked as the server expands it
    const std::string dir = fs::path(file).parent_path().string();
    std::string base_dir = dir;
    if (!sw.base_file().empty()) {
      if (sw.has_base()) {
        std::cerr << "capturectl: " << file << ": base_file: give either base or base_file, not both\n";
        return false;
      }
      const std::string path = (fs::path(dir) / sw.base_file()).string();
      base_dir = fs::path(path).parent_path().string();
      if (!io::read_file(path, text, err) || !io::parse_scenario_json(text, *sw.mutable_base(), fe)) {
        std::cerr << "capturectl: " << file << ": base_file: " << io::escape_control(err.empty() ? fe.to_string() : err) << "\n";
        return false;
      }
      sw.clear_base_file();
    }
    if (!io::resolve_urdf_file(*sw.mutable_base(), base_dir, io::robots_dir(g_robots), fe)) {
      std::cerr << "capturectl: " << file << ": base." << io::escape_control(fe.to_string()) << "\n";
      return false;
    }
    v1::Sweep expanded;
    std::vector<std::string> errors;
    const bool ok = map::map_sweep(sw, expanded, errors);
    for (const auto& e : errors) std::cerr << "capturectl: " << file << ": " << io::escape_control(e) << "\n";
    return ok;
  }
  const auto errors = io::prepare_sweep(sw, fs::path(file).parent_path().string(), io::robots_dir(g_robots));
  for (const auto& e : errors) std::cerr << "capturectl: " << file << ": " << io::escape_control(e.to_string()) << "\n";
  return errors.empty();
}

int watch_sweep(Client& c, const std::string& id) {
  v1::WatchSweepRequest req;
  req.set_name(sweep_name(id));
  auto ctx = c.ctx(0);  // no deadline: a watch lasts as long as the sweep
  auto reader = c.stub().WatchSweep(ctx.get(), req);
  v1::WatchSweepResponse msg;
  v1::SweepRun last;
  while (reader->Read(&msg)) {
    last = msg.sweep();
    print_sweep(last);
  }
  const grpc::Status st = reader->Finish();
  if (!st.ok()) return fail(st);
  print_statistics(last);
  return last.state() == v1::Run::DONE ? 0 : last.state() == v1::Run::CANCELLED ? 3 : 1;
}

/// Every sample run of a sweep (ListRuns, filtered by the sweep, all pages).
bool sweep_runs(Client& c, const std::string& name, std::vector<v1::Run>& runs, grpc::Status& st) {
  v1::ListRunsRequest req;
  req.set_sweep(name);
  req.set_page_size(1000);
  do {
    v1::ListRunsResponse resp;
    auto ctx = c.ctx();
    st = c.stub().ListRuns(ctx.get(), req, &resp);
    if (!st.ok()) return false;
    runs.insert(runs.end(), resp.runs().begin(), resp.runs().end());
    req.set_page_token(resp.next_page_token());
  } while (!req.page_token().empty());
  return true;
}

/// statistics.json, sweep.csv and sweep.json of an ended sweep, all or none
/// (as cmd_fetch writes a run's files), byte-identical to capture-sim sweep's.
int write_sweep_files(Client& c, const v1::SweepRun& s, const std::string& out) {
  if (!sweep_ended(s.state())) {
    std::cerr << "capturectl: " << io::escape_control(s.name()) << " is " << state_name(s.state())
              << ": its files are written once it has ended; nothing written\n";
    return 1;
  }
  std::vector<v1::Run> runs;
  grpc::Status st;
  if (!sweep_runs(c, s.name(), runs, st)) return fail(st);
  // One row per (point, solver), in order; a sample that did not run to its end: MISSING.
  const v1::Sweep& sw = s.sweep();
  const long n = io::sweep_size(sw);
  const int ns = io::sweep_solver_count(sw);
  std::vector<const v1::RunSummary*> by_run(static_cast<std::size_t>(n) * ns, nullptr);
  for (const auto& r : runs) {
    const bool ran = r.state() == v1::Run::DONE || r.state() == v1::Run::FAILED;
    if (ran && r.sweep_point() >= 0 && r.sweep_point() < n && r.sweep_solver() >= 0 && r.sweep_solver() < ns)
      by_run[static_cast<std::size_t>(r.sweep_point() * ns + r.sweep_solver())] = &r.summary();
  }
  std::string csv = io::sweep_csv_header(sw) + "\n";
  for (long k = 0; k < n; ++k) {
    const auto values = io::sweep_point(sw, k);
    for (int j = 0; j < ns; ++j) {
      v1::RunSummary missing;
      missing.set_outcome("MISSING");
      const v1::RunSummary* summary = by_run[static_cast<std::size_t>(k * ns + j)];
      csv += io::sweep_csv_row(sw, k, j, values, summary ? *summary : missing) + "\n";
    }
  }
  std::string err;
  bool created = false;
  const int dir = open_result_dir(out, created, err);
  if (dir < 0) {
    std::cerr << "capturectl: " << err << "\n";
    return 1;
  }
  int rc = 1;
  {
    TempFile stats(dir, "statistics.json"), table(dir, "sweep.csv"), recorded(dir, "sweep.json");
    const std::pair<TempFile*, std::string> files[] = {
        {&stats, io::statistics_json(s.statistics())}, {&table, csv}, {&recorded, io::message_json(sw)}};
    bool ok = true;
    for (const auto& [f, bytes] : files) ok = ok && f->open(err) && f->write(bytes) && f->close(err);
    for (const auto& [f, bytes] : files) ok = ok && f->commit(err);
    if (!ok) std::cerr << "capturectl: " << out << ": " << (err.empty() ? std::strerror(errno) : err) << "\n";
    else rc = 0;
  }
  ::close(dir);
  if (rc != 0 && created) {
    std::error_code ec;
    fs::remove(out, ec);
  } else if (rc == 0) {
    std::printf("%s: wrote %s, sweep.csv and sweep.json\n", io::escape_control(s.name()).c_str(),
                (fs::path(out) / "statistics.json").c_str());
  }
  return rc;
}

int cmd_sweep(Client& c, const std::string& action, const std::string& arg, const std::string& request_id, bool watch,
              const std::string& out) {
  if (action == "submit") {
    v1::SubmitSweepRequest req;
    if (!load_sweep(arg, *req.mutable_sweep())) return 1;
    req.set_request_id(request_id);
    v1::SweepRun s;
    auto ctx = c.ctx(std::max(c.options().timeout, 60.0));  // every point is validated before the reply
    const grpc::Status st = c.stub().SubmitSweep(ctx.get(), req, &s);
    if (!st.ok()) return fail(st);
    std::printf("%s\n", io::escape_control(s.name()).c_str());
    std::fflush(stdout);
    return watch ? watch_sweep(c, s.name()) : 0;
  }
  if (action == "watch") return watch_sweep(c, arg);
  if (action == "get" || action == "cancel") {
    v1::SweepRun s;
    auto ctx = c.ctx();
    grpc::Status st;
    if (action == "get") {
      v1::GetSweepRequest req;
      req.set_name(sweep_name(arg));
      st = c.stub().GetSweep(ctx.get(), req, &s);
    } else {
      v1::CancelSweepRequest req;
      req.set_name(sweep_name(arg));
      st = c.stub().CancelSweep(ctx.get(), req, &s);
    }
    if (!st.ok()) return fail(st);
    print_sweep(s);
    print_statistics(s);
    return action == "get" && !out.empty() ? write_sweep_files(c, s, out) : 0;
  }
  // list
  v1::ListSweepsRequest req;
  do {
    v1::ListSweepsResponse resp;
    auto ctx = c.ctx();
    const grpc::Status st = c.stub().ListSweeps(ctx.get(), req, &resp);
    if (!st.ok()) return fail(st);
    for (const auto& s : resp.sweeps()) print_sweep(s);
    req.set_page_token(resp.next_page_token());
  } while (!req.page_token().empty());
  return 0;
}

int cmd_health(Client& c) {
  auto stub = grpc::health::v1::Health::NewStub(c.channel());
  grpc::health::v1::HealthCheckRequest req;
  grpc::health::v1::HealthCheckResponse resp;
  auto ctx = c.ctx(3);
  const grpc::Status st = stub->Check(ctx.get(), req, &resp);
  if (!st.ok()) return fail(st);
  const bool serving = resp.status() == grpc::health::v1::HealthCheckResponse::SERVING;
  std::printf("%s\n", grpc::health::v1::HealthCheckResponse::ServingStatus_Name(resp.status()).c_str());
  return serving ? 0 : 4;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"capturectl: drive and observe capture-server runs"};
  Options o;
  if (const char* env = std::getenv("CAPTURE_SERVER")) o.server = env;
  app.add_option("--server", o.server, "capture-server address (env CAPTURE_SERVER)")->capture_default_str();
  app.add_option("--timeout", o.timeout, "[s] deadline of each call")->capture_default_str();
  if (const char* env = std::getenv("CAPTURE_TOKEN")) o.token = env;
  app.add_option("--token", o.token, "bearer token (env CAPTURE_TOKEN)");
  app.add_option("--tls-ca", o.tls_ca, "CA certificate (PEM): connect over TLS");
  app.add_option("--tls-cert", o.tls_cert, "client certificate (PEM), for mTLS");
  app.add_option("--tls-key", o.tls_key, "client key (PEM), for mTLS");
  app.add_option("--dds-domain", o.dds_domain, "DDS domain of the server")->check(CLI::Range(0, 230))->capture_default_str();
  app.add_option("--dds-config", o.dds_config, "Cyclone DDS XML config (default: loopback only)");
  app.require_subcommand(1);

  std::string file, id, out, request_id, state_filter, mcap;
  bool watch = false, use_grpc = false;
  double wait_timeout = 0, rtf = std::nan("");  // rtf: not given
  auto* submit = app.add_subcommand("submit", "submit a scenario file; prints the run name");
  submit->add_option("file", file)->required();
  submit->add_option("--request-id", request_id, "idempotency key");
  submit->add_option("--realtime-factor", rtf, "override sim.realtime_factor (0: unpaced, else [0.01, 1000]; 1: wall clock; the server validates it)");
  submit->add_flag("--watch", watch, "watch the run until it ends");
  submit->add_flag("--grpc", use_grpc, "with --watch: use the WatchRun stream instead of DDS");
  auto* validate = app.add_subcommand("validate", "ask the server to validate a scenario file");
  validate->add_option("file", file)->required();
  for (auto* sub : {submit, validate})
    sub->add_option("--robots", g_robots, "robot library searched for robot.urdf_file after the scenario's folder "
                                          "(default: $CAPTURE_ROBOTS, else the shipped robots/)");
  auto* status = app.add_subcommand("status", "state and progress of a run");
  status->add_option("id", id)->required();
  auto* list = app.add_subcommand("list", "runs, newest first");
  list->add_option("--state", state_filter, "QUEUED, RUNNING, DONE, FAILED or CANCELLED");
  auto* cancel = app.add_subcommand("cancel", "cancel a queued or running run");
  cancel->add_option("id", id)->required();
  auto* wait = app.add_subcommand("wait", "wait until a run ends");
  wait->add_option("id", id)->required();
  wait->add_option("--max-wait", wait_timeout, "[s] give up after this long (0: never)");
  auto* watchc = app.add_subcommand("watch", "live lines of a run: time, phase, capture error, reaction torque");
  watchc->add_option("id", id)->required();
  watchc->add_flag("--grpc", use_grpc, "use the WatchRun stream instead of DDS");
  auto* fetch = app.add_subcommand("fetch", "write trajectory.csv, summary.json and scenario.json of a finished run (all or none)");
  fetch->add_option("id", id)->required();
  fetch->add_option("--out", out)->required();
  fetch->add_option("--mcap", mcap, "also write the run as an MCAP file of ROS 2 messages (Foxglove; docs/ros2.md)");
  auto* health = app.add_subcommand("health", "grpc.health.v1 check");
  auto* plotc = app.add_subcommand("plot", "fetch a finished run and render the paper's figures");
  plotc->add_option("id", id)->required();
  plotc->add_option("--out", out, "folder: the run's files, and figures/ with PNG and SVG")->required();
  // Campaigns.
  auto* sweepc = app.add_subcommand("sweep", "campaigns on the server: submit, watch, get, list, cancel");
  sweepc->require_subcommand(1);
  auto* ssubmit = sweepc->add_subcommand("submit", "submit a sweep file (base_file, robot.urdf_file inlined); prints its name");
  ssubmit->add_option("file", file)->required();
  ssubmit->add_option("--request-id", request_id, "idempotency key");
  ssubmit->add_flag("--watch", watch, "watch the sweep until it ends, then print its statistics");
  ssubmit->add_option("--robots", g_robots, "robot library searched for robot.urdf_file after the base's folder");
  auto* swatch = sweepc->add_subcommand("watch", "progress lines until the sweep ends, then its statistics");
  swatch->add_option("id", id)->required();
  auto* sget = sweepc->add_subcommand("get", "state, progress and (once ended) statistics of a sweep");
  sget->add_option("id", id)->required();
  sget->add_option("--out", out, "folder: statistics.json, sweep.csv and sweep.json (as capture-sim sweep writes them)");
  auto* slist = sweepc->add_subcommand("list", "sweeps, newest first");
  auto* scancel = sweepc->add_subcommand("cancel", "cancel every queued or running sample of a sweep");
  scancel->add_option("id", id)->required();
  CLI11_PARSE(app, argc, argv);

  Client c(o);
  if (*submit) {
    v1::SubmitScenarioRequest req;
    if (!load_scenario(file, *req.mutable_scenario())) return 1;
    if (!std::isnan(rtf)) req.mutable_scenario()->mutable_sim()->set_realtime_factor(rtf);
    req.set_request_id(request_id);
    v1::Run r;
    auto ctx = c.ctx();
    const grpc::Status st = c.stub().SubmitScenario(ctx.get(), req, &r);
    if (!st.ok()) return fail(st);
    std::printf("%s\n", io::escape_control(r.name()).c_str());
    std::fflush(stdout);
    if (!watch) return 0;
    return use_grpc ? watch_grpc(c, r.name()) : watch_dds(c, r.name());
  }
  if (*validate) {
    v1::ValidateScenarioRequest req;
    if (!load_scenario(file, *req.mutable_scenario())) return 1;
    v1::ValidateScenarioResponse resp;
    auto ctx = c.ctx();
    const grpc::Status st = c.stub().ValidateScenario(ctx.get(), req, &resp);
    if (!st.ok()) return fail(st);
    for (const auto& v : resp.violations())
      std::fprintf(stderr, "%s: %s: %s\n", file.c_str(), io::escape_control(v.field()).c_str(),
                   io::escape_control(v.description()).c_str());
    for (const auto& v : resp.warnings())
      std::fprintf(stderr, "%s: warning: %s: %s\n", file.c_str(), io::escape_control(v.field()).c_str(),
                   io::escape_control(v.description()).c_str());
    if (resp.valid()) std::printf("%s: valid\n", file.c_str());
    return resp.valid() ? 0 : 1;
  }
  if (*status) return print_run_call<v1::GetRunRequest>(c, id, &v1::CaptureService::Stub::GetRun);
  if (*list) {
    v1::ListRunsRequest req;
    if (!state_filter.empty()) {
      v1::Run::State s;
      if (!v1::Run::State_Parse(state_filter, &s)) {
        std::cerr << "capturectl: --state: unknown state " << state_filter << "\n";
        return 1;
      }
      req.set_state(s);
    }
    do {
      v1::ListRunsResponse resp;
      auto ctx = c.ctx();
      const grpc::Status st = c.stub().ListRuns(ctx.get(), req, &resp);
      if (!st.ok()) return fail(st);
      for (const auto& r : resp.runs()) print_run(r);
      req.set_page_token(resp.next_page_token());
    } while (!req.page_token().empty());
    return 0;
  }
  if (*cancel) return print_run_call<v1::CancelRunRequest>(c, id, &v1::CaptureService::Stub::CancelRun);
  if (*wait) return cmd_wait(c, id, wait_timeout);
  if (*watchc) return use_grpc ? watch_grpc(c, id) : watch_dds(c, id);
  if (*fetch) {
    std::string err;
    if (!mcap.empty() && !ros2::check_mcap_path(mcap, err)) {  // before anything is fetched
      std::cerr << "capturectl: " << io::escape_control(err) << "\n";
      return 1;
    }
    if (const int rc = cmd_fetch(c, id, out); rc != 0 || mcap.empty()) return rc;
    ros2::McapStats st;
    if (!ros2::write_run_mcap(out, mcap, err, &st)) {
      std::cerr << "capturectl: " << io::escape_control(err) << "\n";
      return 1;
    }
    std::printf("%s: MCAP, %zu rows, %zu messages, %zu bytes\n", mcap.c_str(), st.rows, st.messages, st.bytes);
    return 0;
  }
  if (*health) return cmd_health(c);
  if (*sweepc) {
    const std::string action = *ssubmit ? "submit" : *swatch ? "watch" : *sget ? "get" : *slist ? "list" : "cancel";
    return cmd_sweep(c, action, *ssubmit ? file : id, request_id, watch, out);
  }
  if (*plotc) {
    if (const int rc = cmd_fetch(c, id, out); rc != 0) return rc;
    plot::RunFiles run;
    std::string err;
    if (!plot::load_run(out, run, err) || !plot::render_run(run, (fs::path(out) / "figures").string(), err)) {
      std::cerr << "capturectl: " << err << "\n";
      return 1;
    }
    std::printf("figures in %s/figures (strobe, abscissa, joints, capture_error; .png and .svg)\n", out.c_str());
    return 0;
  }
  return 1;
}
