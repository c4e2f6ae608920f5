// capture-server: hosts capture runs behind capture.v1.CaptureService (gRPC),
// stores them in SQLite, streams them live over Cyclone DDS.
//
// Shutdown on SIGTERM/SIGINT: (1) health reports NOT_SERVING, (2) new
// submissions get UNAVAILABLE and the listener stops, (3) runs in flight
// finish or are checkpointed back to QUEUED after --drain-timeout,
// (4) DDS and the store close.
#include <malloc.h>
#include <CLI/CLI.hpp>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/impl/server_builder_option.h>
#include <grpcpp/support/server_interceptor.h>

#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <csignal>
#include <fstream>
#include <sstream>
#include <string_view>
#include <thread>

#include "dds/live.h"
#include "net/address.h"
#include "scenario/scenario_io.h"
#include "server/log.h"
#include "server/ros2_publisher.h"
#include "server/service.h"

using namespace capture;
using namespace capture::server;

namespace {

/// Stands in for the builder plugins on the probe server: registers nothing, but
/// says it has synchronous methods, so that the server polls the queues gRPC's
/// default health service (added at start) is served from.
class HealthOnlyPlugin : public grpc::ServerBuilderPlugin {
 public:
  std::string name() override { return "capture_health_only"; }
  void InitServer(grpc::ServerInitializer*) override {}
  void Finish(grpc::ServerInitializer*) override {}
  void ChangeArguments(const std::string&, void*) override {}
  bool has_sync_methods() const override { return true; }
};

/// Replaces every builder plugin (reflection above all) of one ServerBuilder.
/// Linking grpc++_reflection registers its plugin for every ServerBuilder of the
/// process at static initialisation: the probe server served reflection too.
class HealthOnly : public grpc::ServerBuilderOption {
 public:
  void UpdateArguments(grpc::ChannelArguments*) override {}
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* plugins) override {
    plugins->clear();
    plugins->push_back(std::make_unique<HealthOnlyPlugin>());
  }
};

/// Reflection (grpc.reflection.*) with tokens on: any valid token. A server
/// interceptor cannot refuse a call outright, so for a caller without one every
/// request is emptied before the reflection service sees it (it answers nothing
/// but an error) and the call ends UNAUTHENTICATED.
class ReflectionAuth : public grpc::experimental::Interceptor {
 public:
  ReflectionAuth(grpc::experimental::ServerRpcInfo* info, const Auth& auth) : info_(info), auth_(auth) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* m) override {
    using H = grpc::experimental::InterceptionHookPoints;
    if (m->QueryInterceptionHookPoint(H::POST_RECV_INITIAL_METADATA)) {
      const auto* ctx = dynamic_cast<const grpc::ServerContext*>(info_->server_context());
      Identity who;
      denied_ = ctx ? auth_.authenticate(ctx, who) : grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "no call context");
      if (!denied_.ok()) warn("", "reflection refused: " + denied_.error_message());
    }
    if (!denied_.ok()) {
      if (m->QueryInterceptionHookPoint(H::POST_RECV_MESSAGE) && m->GetRecvMessage())
        static_cast<google::protobuf::Message*>(m->GetRecvMessage())->Clear();
      if (m->QueryInterceptionHookPoint(H::PRE_SEND_STATUS))
        m->ModifySendStatus({denied_.error_code(), "reflection needs a bearer token: " + denied_.error_message()});
    }
    m->Proceed();
  }

 private:
  grpc::experimental::ServerRpcInfo* info_;
  const Auth& auth_;
  grpc::Status denied_;
};

class ReflectionAuthFactory : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit ReflectionAuthFactory(const Auth& auth) : auth_(auth) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(grpc::experimental::ServerRpcInfo* info) override {
    const char* method = info->method();
    if (!method || std::string_view(method).rfind("/grpc.reflection.", 0) != 0) return nullptr;
    return new ReflectionAuth(info, auth_);
  }

 private:
  const Auth& auth_;
};

}  // namespace

int main(int argc, char** argv) {
  // Trajectory chunks are buffers of a few hundred KiB, one per run in
  // flight. glibc would map and unmap each (and trim its per-thread heaps),
  // and every unmap of a multi-threaded process interrupts the other cores
  // to flush their TLBs: measured as kernel time in the workers and as
  // latency in the API threads. Keep such buffers on the heap, reused.
  // 32 MiB is glibc's largest mmap threshold on 64-bit; free heap tops past
  // 16 MiB still go back to the system. (A refusal is harmless: a bit slower.)
  const bool heap_tuned = mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1 && mallopt(M_TRIM_THRESHOLD, 16 << 20) == 1;
  CLI::App app{"capture-server: reactionless capture simulations as a service"};
  std::string listen = "127.0.0.1:50051", data_dir = "capture-data", dds_config, log_level = "info", log_format = "text",
              port_file, sync = "normal";
  int workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int max_queue = 64, dds_domain = 0;
  double dds_rate = 50.0, drain_timeout = 10.0, max_run_seconds = 3600.0;
  bool dds_reliable = false;
  bool ros2_topics = false;  // the ROS 2-typed mirror of the live topics
  app.add_option("--listen", listen, "gRPC address (host:port; port 0 picks one)")->capture_default_str();
  app.add_option("--data-dir", data_dir, "SQLite store folder")->capture_default_str();
  app.add_option("--workers", workers, "simulation threads (default: one per core)")->check(CLI::Range(1, 256))->capture_default_str();
  int rpc_threads = 32;
  app.add_option("--rpc-threads", rpc_threads, "gRPC threads kept for concurrent calls (more are started when needed)")
      ->check(CLI::Range(2, 1024))
      ->capture_default_str();
  app.add_option("--max-queue", max_queue, "queued runs before RESOURCE_EXHAUSTED")->check(CLI::Range(1, 1000000))->capture_default_str();
  app.add_option("--dds-domain", dds_domain, "DDS domain id; -1 turns live streaming off")->check(CLI::Range(-1, 230))->capture_default_str();
  app.add_option("--dds-config", dds_config, "Cyclone DDS XML config file (default: loopback only, multicast off)");
  app.add_option("--dds-rate", dds_rate, "[Hz] RunState samples per run; 0: every step")->check(CLI::Range(0.0, 1e6))->capture_default_str();
  app.add_flag("--dds-reliable", dds_reliable, "RunState reliable instead of best-effort");
  int dds_retained_runs = DdsOptions{}.retained_runs;
  app.add_option("--dds-retained-runs", dds_retained_runs,
                 "ended runs whose DDS instances are kept for late joiners; older ones are unregistered")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  app.add_flag("--ros2-topics", ros2_topics,
               "also publish each running run as ROS 2 topics (rt/capture/run_<id>/..., rt/tf; docs/ros2.md)");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error")->capture_default_str();
  app.add_option("--log-format", log_format, "text|json")->check(CLI::IsMember({"text", "json"}))->capture_default_str();
  std::string health_listen;
  app.add_option("--health-listen", health_listen,
                 "a second, plaintext listener serving grpc.health.v1 only (Kubernetes probes)");
  app.add_option("--port-file", port_file, "write the bound host:port here once serving");
  app.add_option("--sync", sync, "SQLite synchronous: normal (crash-safe) | full (power-loss-safe)")
      ->check(CLI::IsMember({"normal", "full"}))->capture_default_str();
  // The store backend (SQLite in --data-dir by default, or a shared PostgreSQL).
  std::string store_uri = "sqlite", store_password_file;
  app.add_option("--store", store_uri,
                 "sqlite (the data dir) | postgres://user@host:port/db?sslmode=verify-full&sslrootcert=ca.pem "
                 "(no password here: --store-password-file, PGPASSWORD or PGPASSFILE); several servers on one "
                 "PostgreSQL database are replicas of one service (docs/replicas.md)")
      ->envname("CAPTURE_STORE")  // from a Kubernetes Secret, never on a command line
      ->capture_default_str();
  app.add_option("--store-password-file", store_password_file, "PostgreSQL: a file whose first line is the password")
      ->envname("CAPTURE_STORE_PASSWORD_FILE");
  app.add_option("--drain-timeout", drain_timeout, "[s] on shutdown, wait this long for runs in flight")
      ->check(CLI::Range(0.0, 3600.0))->capture_default_str();
  std::string tls_cert, tls_key, tls_client_ca, tokens_file;
  bool insecure = false;
  app.add_option("--tls-cert", tls_cert, "server certificate (PEM): serve gRPC over TLS");
  app.add_option("--tls-key", tls_key, "server private key (PEM)");
  app.add_option("--tls-client-ca", tls_client_ca, "CA (PEM) for client certificates: require and verify them (mTLS)");
  app.add_option("--tokens", tokens_file, "bearer tokens file (`TOKEN ROLE NAME` per line; roles viewer, operator, admin)");
  app.add_flag("--insecure", insecure, "allow plaintext gRPC on a non-loopback address");
  StreamLimits limits;
  app.add_option("--max-streams", limits.max_streams,
                 "WatchRun + GetRunResult streams open at once on the server; past it RESOURCE_EXHAUSTED")
      ->check(CLI::Range(1, 100000))->capture_default_str();
  app.add_option("--max-streams-per-token", limits.max_streams_per_token,
                 "the same, per token identity (without --tokens every caller is one identity, \"local\")")
      ->check(CLI::Range(1, 100000))->capture_default_str();
  std::size_t watch_buffer_bytes = ManagerOptions{}.watch_buffer_bytes;
  app.add_option("--watch-buffer-bytes", watch_buffer_bytes,
                 "[B] queued per WatchRun stream; a slower reader loses samples (counted), the run never waits")
      ->check(CLI::Range(std::size_t{4096}, std::size_t{64} << 20))->capture_default_str();
  app.add_option("--max-run-seconds", max_run_seconds, "[s] wall-clock budget of one run (0: none); past it, FAILED")
      ->check(CLI::Range(0.0, 1e7))->capture_default_str();
  double max_run_mib = io::Limits::kMaxRunBytes / (1024 * 1024), min_free_mib = 64;
  app.add_option("--max-run-mib", max_run_mib,
                 "[MiB] stored trajectory of one run (estimated from the scenario); at most the validation cap")
      ->check(CLI::Range(1.0, io::Limits::kMaxRunBytes / (1024 * 1024)))->capture_default_str();
  app.add_option("--min-free-mib", min_free_mib,
                 "[MiB] disk budget: submissions are refused unless the data dir's free space covers their estimate, "
                 "the queued and running runs' and this margin; -1: no check")
      ->check(CLI::Range(-1.0, 1e12))->capture_default_str();
  // The store, and replica mode on a shared (PostgreSQL) one.
  std::string replica_id;
  double lease_seconds = ManagerOptions{}.lease_seconds;
  app.add_option("--replica-id", replica_id, "this replica's name in the store's leases (default: hostname:pid)")
      ->envname("CAPTURE_REPLICA_ID");
  app.add_option("--lease-seconds", lease_seconds,
                 "[s] replica mode: a run's lease; a replica that dies has its runs run again by another after this")
      ->check(CLI::Range(0.2, 3600.0))->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  std::string err;
  auto read_pem = [&](const std::string& path, std::string& out) {
    std::ifstream f(path);
    std::stringstream ss;
    ss << f.rdbuf();
    out = ss.str();
    return f.good() || !out.empty();
  };
  std::shared_ptr<grpc::ServerCredentials> creds = grpc::InsecureServerCredentials();
  if (tls_cert.empty() != tls_key.empty()) {
    std::fprintf(stderr, "capture-server: --tls-cert and --tls-key go together\n");
    return 2;
  }
  if (!tls_cert.empty()) {
    grpc::SslServerCredentialsOptions o;
    grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
    if (!read_pem(tls_key, pair.private_key) || !read_pem(tls_cert, pair.cert_chain)) {
      std::fprintf(stderr, "capture-server: cannot read --tls-cert/--tls-key\n");
      return 2;
    }
    o.pem_key_cert_pairs.push_back(pair);
    if (!tls_client_ca.empty()) {
      if (!read_pem(tls_client_ca, o.pem_root_certs)) {
        std::fprintf(stderr, "capture-server: cannot read --tls-client-ca %s\n", tls_client_ca.c_str());
        return 2;
      }
      o.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
    }
    creds = grpc::SslServerCredentials(o);
  } else if (!tls_client_ca.empty()) {
    std::fprintf(stderr, "capture-server: --tls-client-ca needs --tls-cert and --tls-key\n");
    return 2;
  }
  net::Address listen_addr, health_addr;
  if (!net::parse_address(listen, "--listen", listen_addr, err) ||
      (!health_listen.empty() && !net::parse_address(health_listen, "--health-listen", health_addr, err))) {
    std::fprintf(stderr, "capture-server: %s\n", err.c_str());
    return 2;
  }
  if (!listen_addr.loopback && tls_cert.empty() && !insecure) {
    std::fprintf(stderr,
                 "capture-server: refusing plaintext gRPC on non-loopback address %s: give --tls-cert/--tls-key, "
                 "or --insecure to accept the risk\n",
                 listen.c_str());
    return 2;
  }
  std::unique_ptr<Auth> auth = std::make_unique<Auth>();
  if (!tokens_file.empty()) {
    auth = Auth::load(tokens_file, err);
    if (!auth) {
      std::fprintf(stderr, "capture-server: %s\n", err.c_str());
      return 2;
    }
  }
  if (!setup_logging(log_level, log_format == "json" ? LogFormat::kJson : LogFormat::kText, err)) {
    std::fprintf(stderr, "capture-server: %s\n", err.c_str());
    return 2;
  }
  if (!heap_tuned) warn("", "glibc refused the heap thresholds (mallopt): trajectory buffers will be mapped per run");
  // Signals go to a dedicated thread (sigwait), never interrupting a worker.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  StoreOptions store_opt;
  store_opt.uri = store_uri;
  store_opt.data_dir = data_dir;
  store_opt.sync = sync == "full" ? Store::Sync::kFull : Store::Sync::kNormal;
  store_opt.password_file = store_password_file;
  auto store = open_store(store_opt, err);
  if (!store) {
    error("", err);
    return 1;
  }
  const bool shared_store = is_postgres_uri(store_uri);
  if (replica_id.empty()) {
    char host[256] = {};
    gethostname(host, sizeof host - 1);
    replica_id = std::string(host) + ":" + std::to_string(getpid());
  }
  std::unique_ptr<LivePublisher> pub;
  if (dds_domain >= 0) {
    DdsOptions o;
    o.domain = dds_domain;
    o.state_reliable = dds_reliable;
    o.retained_runs = dds_retained_runs;
    if (!dds_config.empty()) {
      o.config_xml = dds::read_config(dds_config, err);
      if (o.config_xml.empty()) {
        error("", "--dds-config: " + err);
        return 1;
      }
    }
    pub = make_dds_publisher(o, err);
    if (!pub) {
      error("", "DDS: " + err);
      return 1;
    }
    info("", "DDS domain " + std::to_string(dds_domain) + (dds_config.empty() ? " (loopback config)" : " (" + dds_config + ")") +
                 ", RunState at " + std::to_string(dds_rate) + " Hz, the last " + std::to_string(dds_retained_runs) +
                 " ended runs retained");
    if (ros2_topics) {  // the ROS 2-typed mirror, fed next to the native topics
      Ros2Options ro;
      ro.domain = dds_domain;
      auto ros2 = make_ros2_publisher(ro, err);
      if (!ros2) {
        error("", err);
        return 1;
      }
      std::vector<std::unique_ptr<LivePublisher>> both;
      both.push_back(std::move(pub));
      both.push_back(std::move(ros2));
      pub = std::make_unique<FanoutPublisher>(std::move(both));
      info("", "ROS 2 topics on (rt/capture/run_<id>/..., rt/tf)");
    }
  } else if (ros2_topics) {
    error("", "--ros2-topics needs DDS: --dds-domain must be >= 0");
    return 1;
  } else {
    pub = std::make_unique<NullPublisher>();
    info("", "DDS off (--dds-domain -1)");
  }

  ManagerOptions mo;
  mo.workers = workers;
  mo.max_queue = max_queue;
  mo.publish_rate = dds_rate;
  mo.drain_timeout = drain_timeout;
  mo.max_run_seconds = max_run_seconds;
  mo.max_run_bytes = max_run_mib * 1024 * 1024;
  mo.min_free_bytes = min_free_mib < 0 ? -1.0 : min_free_mib * 1024 * 1024;
  mo.watch_buffer_bytes = watch_buffer_bytes;
  mo.shared_store = shared_store;
  mo.replica_id = replica_id;
  mo.lease_seconds = lease_seconds;
  RunManager manager(*store, *pub, mo);
  CaptureServiceImpl service(manager, *auth, limits);

  grpc::EnableDefaultHealthCheckService(true);
  // The probe port: its own server with gRPC's default health service and nothing else (no
  // builder plugins: the reflection plugin is registered process-wide when linked).
  std::unique_ptr<grpc::Server> probe;
  if (!health_listen.empty()) {
    grpc::ServerBuilder pb;
    pb.SetOption(std::make_unique<HealthOnly>());
    int probe_port = 0;
    pb.AddListeningPort(health_addr.str(), grpc::InsecureServerCredentials(), &probe_port);
    probe = pb.BuildAndStart();
    if (!probe || probe_port == 0) {
      error("", "cannot listen on --health-listen " + health_listen);
      return 1;
    }
    info("", "health probes on " + health_addr.str(probe_port));
  }
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(listen_addr.str(), creds, &port);
  builder.RegisterService(&service);
  if (auth->enabled()) {
    std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
    interceptors.push_back(std::make_unique<ReflectionAuthFactory>(*auth));
    builder.experimental().SetInterceptorCreators(std::move(interceptors));
  }
  builder.SetMaxReceiveMessageSize(4 << 20);
  builder.SetMaxSendMessageSize(4 << 20);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 20000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 10000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 5000);
  // The sync server's thread pool: by default (1..2 pollers) it starts a thread
  // for nearly every concurrent call and ends it after, and a new thread waits
  // a scheduler slice for its first run (measured ~4.5 ms beside busy
  // simulation workers). Keep enough threads for the concurrent calls instead.
  builder.SetSyncServerOption(grpc::ServerBuilder::SyncServerOption::MIN_POLLERS, 2);
  builder.SetSyncServerOption(grpc::ServerBuilder::SyncServerOption::MAX_POLLERS, rpc_threads);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    error("", "cannot listen on " + listen);
    return 1;
  }
  manager.start();
  std::mutex serving_mu;
  auto set_serving = [&](bool serving) {
    std::lock_guard lk(serving_mu);
    for (grpc::Server* s : {server.get(), probe.get()}) {
      if (!s) continue;
      s->GetHealthCheckService()->SetServingStatus(serving);
      s->GetHealthCheckService()->SetServingStatus("capture.v1.CaptureService", serving);
    }
  };
  auto set_alive = [&](bool alive) {  // "liveness": the process works, whatever the store's state
    for (grpc::Server* s : {server.get(), probe.get()})
      if (s) s->GetHealthCheckService()->SetServingStatus("liveness", alive);
  };
  set_alive(true);
  set_serving(true);
  // Readiness follows the shared store: NOT_SERVING while the
  // database does not answer (a load balancer or Kubernetes sends no calls
  // here meanwhile), SERVING again once it does.
  std::atomic<bool> stopping{false};
  std::mutex ready_mu;
  std::condition_variable ready_cv;
  std::thread readiness;
  if (shared_store)
    readiness = std::thread([&] {
      bool ready = true;
      std::unique_lock lk(ready_mu);
      while (!ready_cv.wait_for(lk, std::chrono::seconds(1), [&] { return stopping.load(); })) {
        std::string why;
        const bool now_ready = manager.store_ready(why);
        if (now_ready == ready) continue;
        ready = now_ready;
        if (!stopping) set_serving(ready);
        if (ready) info("", "the store answers again: SERVING");
        else warn("", "the store is unavailable (" + why + "): NOT_SERVING until it answers");
      }
    });
  const std::string bound = listen_addr.str(port);
  if (!port_file.empty()) {
    const std::string tmp = port_file + ".tmp";
    std::ofstream(tmp) << bound << "\n";
    std::rename(tmp.c_str(), port_file.c_str());
  }
  info("", std::string(tls_cert.empty() ? "plaintext" : tls_client_ca.empty() ? "TLS" : "mTLS") + ", " +
               (auth->enabled() ? "bearer tokens required" : "no tokens (single-user)"));
  if (shared_store)
    info("", "serving capture.v1.CaptureService on " + bound + ", " + std::to_string(workers) + " workers, store " +
                 redact_uri(store_uri) + ", replica " + replica_id);
  else
    info("", "serving capture.v1.CaptureService on " + bound + ", data dir " + data_dir + ", " + std::to_string(workers) +
                 " workers, SQLite WAL synchronous=" + sync);

  int sig = 0;
  sigwait(&sigs, &sig);
  info("", std::string("received ") + (sig == SIGTERM ? "SIGTERM" : "SIGINT") + ": draining");
  {
    std::lock_guard lk(ready_mu);
    stopping = true;
  }
  ready_cv.notify_all();
  if (readiness.joinable()) readiness.join();
  set_serving(false);                                                    // 1. not serving
  std::thread drain([&] { manager.drain(); });                         // 3. finish or checkpoint
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(static_cast<int>(drain_timeout) + 2));  // 2.
  drain.join();
  server->Wait();
  if (probe) probe->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
  pub.reset();                                                           // 4. DDS, then the store
  store.reset();
  info("", "stopped");
  return 0;
}
