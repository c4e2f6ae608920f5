// Load generator: N concurrent clients submit real scenarios (the paper's
// cases, short), watch some over the WatchRun stream, and fetch the results,
// for a bounded time, against a running capture-server.
//
//   capture-load --server HOST:PORT --clients 16 --seconds 20 [--duration 2] [--watch-every 8]
//   capture-load --server H:P1,H:P2,H:P3 ...   (replicas; client c submits to server c mod 3)
//
// Reports submit latency p50/p99, completed runs/s, simulated seconds per
// wall second, and any errors beyond the expected RESOURCE_EXHAUSTED.
// Beside submit it times a reference call under the same load: GetRun on a
// stored run, every 5 ms from a thread of its own. GetRun touches no write
// path, so its tail is the floor this machine sets for any RPC at that
// moment (CPU shared with the workers and the load generator itself).
#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "capture/v1/service.grpc.pb.h"
#include "dds/live.h"
#include "scenario/scenario_io.h"

using namespace capture;
using clk = std::chrono::steady_clock;

int main(int argc, char** argv) {
  CLI::App app{"capture-load: a bounded load on capture-server"};
  std::string server = "127.0.0.1:50051", scenarios_dir = "scenarios";
  int clients = 16, watch_every = 8;
  double seconds = 20, duration = 2.0;
  app.add_option("--server", server, "HOST:PORT, or several comma-separated (replicas of one service: the clients take turns)");
  app.add_option("--clients", clients)->check(CLI::Range(1, 256));
  app.add_option("--seconds", seconds, "[s] how long the load lasts")->check(CLI::Range(1.0, 600.0));
  app.add_option("--duration", duration, "[s] simulated duration of each run")->check(CLI::Range(0.01, 20.0));
  app.add_option("--watch-every", watch_every, "one submission in K is watched to its end over WatchRun");
  app.add_option("--scenarios", scenarios_dir);
  int dds_domain = -1;
  app.add_option("--dds-reader", dds_domain,
                 "DDS domain: also read every RunState sample the server publishes, as a dashboard would (-1: none)");
  CLI11_PARSE(app, argc, argv);

  std::vector<v1::Scenario> cases;
  for (const char* n : {"paper_t1_45deg_parametric_lse", "paper_t1_45deg_free_shape_lse", "paper_t2_0deg_parametric_lse",
                        "paper_t2_0deg_free_shape_lse"}) {
    std::string text, err;
    io::FieldError fe;
    v1::Scenario sc;
    if (!io::read_file(scenarios_dir + "/" + n + ".json", text, err) || !io::parse_scenario_json(text, sc, fe)) {
      std::fprintf(stderr, "capture-load: cannot read %s/%s.json\n", scenarios_dir.c_str(), n);
      return 1;
    }
    sc.mutable_sim()->set_duration(duration);
    sc.mutable_sim()->set_realtime_factor(0);
    cases.push_back(sc);
  }
  std::vector<std::shared_ptr<grpc::Channel>> channels;
  for (std::size_t at = 0; at <= server.size();) {
    const std::size_t comma = std::min(server.find(',', at), server.size());
    const std::string one = server.substr(at, comma - at);
    at = comma + 1;
    if (one.empty()) continue;
    channels.push_back(grpc::CreateChannel(one, grpc::InsecureChannelCredentials()));
    if (!channels.back()->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(5))) {
      std::fprintf(stderr, "capture-load: cannot reach %s\n", one.c_str());
      return 1;
    }
  }
  if (channels.empty()) {
    std::fprintf(stderr, "capture-load: --server: no address\n");
    return 1;
  }
  auto channel = channels.front();
  std::mutex mu;
  std::vector<double> submit_ms;
  std::map<std::string, long> errors;
  std::atomic<long> exhausted{0}, submitted{0}, fetched{0}, watched{0};
  std::vector<std::string> names;
  std::string probe_run;  ///< the first run stored: the reference GetRun reads it
  const auto t0 = clk::now();
  const auto until = t0 + std::chrono::duration<double>(seconds);
  // A live reader, so publishing costs what it costs with a dashboard watching.
  std::unique_ptr<dds::Participant> participant;
  std::atomic<long> dds_samples{0};
  std::atomic<bool> reading{true};
  std::thread dds_thread;
  if (dds_domain >= 0) {
    std::string err;
    participant = dds::Participant::create(dds_domain, "", err);
    if (!participant) {
      std::fprintf(stderr, "capture-load: DDS: %s\n", err.c_str());
      return 1;
    }
    const dds_entity_t reader = participant->make_state_reader(dds::QosOptions{}, 1000);
    dds_thread = std::thread([&, reader] {
      void* buf[256];
      dds_sample_info_t info[256];
      while (reading) {
        for (auto& b : buf) b = nullptr;
        const int n = dds_take(reader, buf, info, 256, 256);
        if (n > 0) {
          for (int i = 0; i < n; ++i) dds_samples += info[i].valid_data ? 1 : 0;
          dds_return_loan(reader, buf, n);
        } else {
          std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
      }
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // discovery
  }
  std::vector<double> probe_ms;
  std::atomic<bool> probing{true};
  std::thread probe([&] {
    auto stub = v1::CaptureService::NewStub(channel);
    std::string name;
    while (probing && name.empty()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      std::lock_guard lk(mu);
      name = probe_run;
    }
    while (probing) {
      v1::GetRunRequest g;
      g.set_name(name);
      v1::Run r;
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
      const auto s0 = clk::now();
      const grpc::Status st = stub->GetRun(&ctx, g, &r);
      const double ms = std::chrono::duration<double, std::milli>(clk::now() - s0).count();
      if (st.ok()) probe_ms.push_back(ms);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c)
    threads.emplace_back([&, c] {
      auto stub = v1::CaptureService::NewStub(channels[static_cast<std::size_t>(c) % channels.size()]);  // one HTTP/2 connection per server, many streams
      long k = 0;
      // A well-behaved client backs off on RESOURCE_EXHAUSTED: exponentially
      // from 20 ms to 320 ms with +-50% jitter (seeded: the same every run),
      // reset by a success. The queue drains in ~0.5 s, so it stays non-empty.
      std::mt19937 rng(static_cast<unsigned>(c) + 1u);
      double backoff_ms = 20.0;
      std::vector<std::string> mine;
      while (clk::now() < until) {
        v1::SubmitScenarioRequest req;
        *req.mutable_scenario() = cases[(c + k) % cases.size()];
        v1::Run run;
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
        const auto s0 = clk::now();
        const grpc::Status st = stub->SubmitScenario(&ctx, req, &run);
        const double ms = std::chrono::duration<double, std::milli>(clk::now() - s0).count();
        ++k;
        if (st.ok()) {
          backoff_ms = 20.0;
          ++submitted;
          mine.push_back(run.name());
          std::lock_guard lk(mu);
          submit_ms.push_back(ms);
          if (probe_run.empty()) probe_run = run.name();
        } else if (st.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) {
          ++exhausted;
          const double jitter = std::uniform_real_distribution<double>(0.5, 1.5)(rng);
          std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(backoff_ms * jitter));
          backoff_ms = std::min(320.0, backoff_ms * 2.0);
          continue;
        } else {
          std::lock_guard lk(mu);
          ++errors[std::to_string(st.error_code()) + " " + st.error_message()];
          continue;
        }
        if (watch_every > 0 && k % watch_every == 0) {
          grpc::ClientContext wctx;
          wctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
          v1::WatchRunRequest w;
          w.set_name(run.name());
          auto reader = stub->WatchRun(&wctx, w);
          v1::WatchRunResponse m;
          while (reader->Read(&m)) {
          }
          if (reader->Finish().ok()) ++watched;
        }
      }
      std::lock_guard lk(mu);
      names.insert(names.end(), mine.begin(), mine.end());
    });
  for (auto& t : threads) t.join();
  probing = false;
  probe.join();
  const double load_wall = std::chrono::duration<double>(clk::now() - t0).count();
  // Completed runs and simulated time: every acknowledged run is waited for and fetched.
  auto stub = v1::CaptureService::NewStub(channel);
  long done = 0;
  double sim_seconds = 0;
  for (const auto& n : names) {
    v1::Run r;
    for (;;) {
      grpc::ClientContext ctx;
      v1::GetRunRequest g;
      g.set_name(n);
      if (!stub->GetRun(&ctx, g, &r).ok()) break;
      if (r.state() == v1::Run::DONE || r.state() == v1::Run::FAILED || r.state() == v1::Run::CANCELLED) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (r.state() == v1::Run::DONE) ++done, sim_seconds += r.sim_time();
    grpc::ClientContext fctx;
    v1::GetRunResultRequest gr;
    gr.set_name(n);
    auto reader = stub->GetRunResult(&fctx, gr);
    v1::GetRunResultResponse m;
    while (reader->Read(&m)) {
    }
    if (reader->Finish().ok()) ++fetched;
  }
  const double total_wall = std::chrono::duration<double>(clk::now() - t0).count();
  reading = false;
  if (dds_thread.joinable()) dds_thread.join();
  std::sort(submit_ms.begin(), submit_ms.end());
  std::sort(probe_ms.begin(), probe_ms.end());
  auto pct_of = [](const std::vector<double>& v, double p) {
    return v.empty() ? 0.0 : v[std::min(v.size() - 1, std::size_t(p * v.size()))];
  };
  auto pct = [&](double p) { return pct_of(submit_ms, p); };
  std::printf("clients=%d load=%.1fs submitted=%ld exhausted(expected)=%ld watched=%ld fetched=%ld\n", clients, load_wall,
              submitted.load(), exhausted.load(), watched.load(), fetched.load());
  std::printf("submit latency: p50=%.3f ms p99=%.3f ms max=%.3f ms\n", pct(0.50), pct(0.99), submit_ms.empty() ? 0 : submit_ms.back());
  std::printf("reference GetRun under the same load (%zu calls): p50=%.3f ms p99=%.3f ms max=%.3f ms\n", probe_ms.size(),
              pct_of(probe_ms, 0.50), pct_of(probe_ms, 0.99), probe_ms.empty() ? 0 : probe_ms.back());
  std::printf("completed: %ld runs in %.1f s = %.1f runs/s; simulated %.1f s = %.1f sim-s per wall-s\n", done, total_wall,
              done / total_wall, sim_seconds, sim_seconds / total_wall);
  long other = 0;
  for (const auto& [e, n] : errors) {
    std::printf("error x%ld: %s\n", n, e.c_str());
    other += n;
  }
  if (dds_domain >= 0) std::printf("DDS RunState samples read: %ld\n", dds_samples.load());
  std::printf("errors beyond RESOURCE_EXHAUSTED: %ld\n", other);
  return other == 0 ? 0 : 1;
}
