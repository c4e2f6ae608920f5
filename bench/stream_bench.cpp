// Streaming benchmark: M concurrent runs paced at real time, the server
// publishing every simulation step (start it with --dds-rate 0
// --dds-reliable); a reliable reader counts samples received and lost.
//
//   capture-stream-bench --server HOST:PORT --dds-domain D --runs M [--duration 5]
#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <thread>

#include "capture/v1/service.grpc.pb.h"
#include "dds/live.h"
#include "scenario/scenario_io.h"

using namespace capture;

int main(int argc, char** argv) {
  CLI::App app{"capture-stream-bench"};
  std::string server = "127.0.0.1:50051", scenario = "scenarios/paper_t1_45deg_parametric_lse.json";
  int domain = 0, runs = 2;
  double duration = 5.0;
  app.add_option("--server", server);
  app.add_option("--dds-domain", domain);
  app.add_option("--runs", runs)->check(CLI::Range(1, 64));
  app.add_option("--duration", duration)->check(CLI::Range(0.1, 60.0));
  app.add_option("--scenario", scenario);
  CLI11_PARSE(app, argc, argv);
  std::string err, text;
  auto p = dds::Participant::create(domain, "", err);
  if (!p) {
    std::fprintf(stderr, "DDS: %s\n", err.c_str());
    return 1;
  }
  dds::QosOptions q;
  q.state_reliable = true;
  const dds_entity_t reader = p->make_state_reader(q, 100000);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // discovery
  v1::Scenario sc;
  io::FieldError fe;
  if (!io::read_file(scenario, text, err) || !io::parse_scenario_json(text, sc, fe)) return 1;
  sc.mutable_sim()->set_duration(duration);
  sc.mutable_sim()->set_realtime_factor(1.0);
  sc.mutable_capture()->set_hold(1000);  // run the whole duration
  auto stub = v1::CaptureService::NewStub(grpc::CreateChannel(server, grpc::InsecureChannelCredentials()));
  std::map<std::string, long> received;
  for (int i = 0; i < runs; ++i) {
    v1::SubmitScenarioRequest req;
    *req.mutable_scenario() = sc;
    v1::Run r;
    grpc::ClientContext ctx;
    if (!stub->SubmitScenario(&ctx, req, &r).ok()) return 1;
    received[r.name().substr(5)] = 0;
  }
  const long expected = std::lround(duration / (sc.sim().has_dt() ? sc.sim().dt() : 1e-3)) + 1;
  const auto t0 = std::chrono::steady_clock::now();
  auto last_rx = t0;
  void* buf[256];
  dds_sample_info_t info[256];
  long total = 0;
  while (std::chrono::steady_clock::now() - last_rx < std::chrono::seconds(3)) {
    for (auto& b : buf) b = nullptr;
    const int n = dds_take(reader, buf, info, 256, 256);
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      auto it = received.find(static_cast<const capture_v1_RunState*>(buf[i])->run_id);
      if (it != received.end()) ++it->second, ++total;
    }
    if (n > 0) {
      dds_return_loan(reader, buf, n);
      last_rx = std::chrono::steady_clock::now();
    } else {
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  }
  const double wall = std::chrono::duration<double>(last_rx - t0).count();
  long lost = 0;
  for (const auto& [id, n] : received) lost += expected - n;
  std::printf("runs=%d at 1 kHz, %.1f s each: received %ld of %ld samples (lost %ld), %.0f samples/s\n", runs, duration, total,
              expected * runs, lost, total / wall);
  return lost == 0 ? 0 : 2;
}
