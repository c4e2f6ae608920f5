// Stalled readers: one run paced at real time, watched by N WatchRun streams
// that never read (at 1000 samples/s each). Reports the run's simulated-time
// progress against the wall clock, how many streams the server accepted and
// refused (--max-streams, --max-streams-per-token), and what the stalled
// streams shed (read at last, after the run ended).
//
//   capture-stall-bench --server HOST:PORT --stalled N [--duration 10]
#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdio>
#include <thread>

#include "capture/v1/service.grpc.pb.h"
#include "scenario/scenario_io.h"

using namespace capture;

int main(int argc, char** argv) {
  CLI::App app{"capture-stall-bench"};
  std::string server = "127.0.0.1:50051", scenario = "scenarios/paper_t1_45deg_free_shape_lse.json";
  int stalled = 16;
  double duration = 10.0;
  app.add_option("--server", server);
  app.add_option("--stalled", stalled, "WatchRun streams that never read")->check(CLI::Range(0, 5000));
  app.add_option("--duration", duration, "[s] simulated (and wall) time of the paced run")->check(CLI::Range(1.0, 120.0));
  app.add_option("--scenario", scenario);
  CLI11_PARSE(app, argc, argv);
  std::string text, err;
  v1::Scenario sc;
  io::FieldError fe;
  if (!io::read_file(scenario, text, err) || !io::parse_scenario_json(text, sc, fe)) {
    std::fprintf(stderr, "cannot read %s\n", scenario.c_str());
    return 1;
  }
  sc.mutable_sim()->set_duration(duration);
  sc.mutable_sim()->set_realtime_factor(1.0);
  sc.mutable_capture()->set_hold(1000);  // run the whole duration
  auto channel = grpc::CreateChannel(server, grpc::InsecureChannelCredentials());
  auto stub = v1::CaptureService::NewStub(channel);
  v1::SubmitScenarioRequest req;
  *req.mutable_scenario() = sc;
  v1::Run run;
  {
    grpc::ClientContext ctx;
    if (grpc::Status st = stub->SubmitScenario(&ctx, req, &run); !st.ok()) {
      std::fprintf(stderr, "submit: %s\n", st.error_message().c_str());
      return 1;
    }
  }
  struct Stream {
    grpc::ClientContext ctx;
    std::unique_ptr<grpc::ClientReader<v1::WatchRunResponse>> reader;
  };
  std::vector<std::unique_ptr<Stream>> streams;
  int accepted = 0, refused = 0;
  for (int i = 0; i < stalled; ++i) {
    auto s = std::make_unique<Stream>();
    v1::WatchRunRequest w;
    w.set_name(run.name());
    w.set_max_rate(1000);
    s->reader = stub->WatchRun(&s->ctx, w);
    s->reader->WaitForInitialMetadata();  // accepted: its first update is out; refused: its status is in
    streams.push_back(std::move(s));
  }
  // Progress: the simulated time reached against the wall time since the run
  // started (the server's start_time), polled each 0.5 s until it ends.
  const auto t0 = std::chrono::steady_clock::now();
  auto secs = [](const google::protobuf::Timestamp& t) { return double(t.seconds()) + 1e-9 * t.nanos(); };
  double sim = 0, wall = 0;
  for (;;) {
    v1::GetRunRequest g;
    g.set_name(run.name());
    v1::Run r;
    grpc::ClientContext ctx;
    if (!stub->GetRun(&ctx, g, &r).ok()) return 1;
    const bool ended = r.state() == v1::Run::DONE || r.state() == v1::Run::FAILED || r.state() == v1::Run::CANCELLED;
    const double now = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    sim = r.sim_time();
    wall = (ended ? secs(r.end_time()) : now) - secs(r.start_time());
    if (ended) break;
    if (std::chrono::steady_clock::now() - t0 > std::chrono::duration<double>(3 * duration + 30)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  // Read the stalled streams at last: their final update carries what they shed.
  long dropped = 0;
  for (auto& s : streams) {
    v1::WatchRunResponse m, last;
    while (s->reader->Read(&m)) last = m;
    const grpc::Status st = s->reader->Finish();
    if (st.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) ++refused;
    else if (st.ok()) ++accepted, dropped += last.stats().dropped_samples();
  }
  std::printf("stalled readers %d (accepted %d, refused RESOURCE_EXHAUSTED %d): simulated %.2f s in %.2f s wall = %.3f sim-s per "
              "wall-s; samples shed by the stalled streams %ld (%.0f per stream)\n",
              stalled, accepted, refused, sim, wall, sim / wall, dropped, accepted ? double(dropped) / accepted : 0.0);
  return 0;
}
