// A small bounded measurement of the two store backends: submit
// (insert) latency p50/p99 with 1 and T concurrent submitters, and claim
// throughput (claim + finish of a run, as a worker does) with 1 and T
// workers. PostgreSQL: a throw-away cluster on 127.0.0.1 with fsync on
// (tests/pg_cluster.h), so commits are as durable as SQLite's --sync full.
//
//   cmake --build --preset dev --target store_bench
//   build/dev/tests/store_bench [--runs N] [--threads T]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "server/store.h"
#include "tests/pg_cluster.h"

using namespace capture::server;
using Clock = std::chrono::steady_clock;

namespace {

double quantile(std::vector<double> xs, double q) {
  if (xs.empty()) return 0;
  std::sort(xs.begin(), xs.end());
  const auto i = static_cast<std::size_t>(std::min<double>(static_cast<double>(xs.size() - 1), q * static_cast<double>(xs.size())));
  return xs[i];
}

/// Inserts `n` runs from `threads` threads; the latency of each [ms].
std::vector<double> inserts(Store& s, const std::string& prefix, int n, int threads) {
  std::vector<double> lat(static_cast<std::size_t>(n));
  std::vector<std::thread> ts;
  const std::string scenario(600, 's');  // about a serialized Scenario's size
  for (int t = 0; t < threads; ++t)
    ts.emplace_back([&, t] {
      for (int i = t; i < n; i += threads) {
        RunRecord r;
        r.id = prefix + std::to_string(i);
        r.request_id = "req-" + r.id;
        r.scenario = scenario;
        r.owner = "local";
        r.create_time_ns = 1;
        std::string err;
        int code = 0;
        const auto t0 = Clock::now();
        if (!s.insert(r, err, code)) std::fprintf(stderr, "insert: %s\n", err.c_str());
        lat[static_cast<std::size_t>(i)] = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      }
    });
  for (auto& t : ts) t.join();
  return lat;
}

/// Claims and finishes runs until none is left; runs per second.
double claims(Store& s, int threads) {
  std::vector<std::thread> ts;
  std::vector<long> done(static_cast<std::size_t>(threads));
  const auto t0 = Clock::now();
  for (int t = 0; t < threads; ++t)
    ts.emplace_back([&, t] {
      for (;;) {
        std::optional<Claim> c;
        if (s.claim("w" + std::to_string(t), std::chrono::seconds(30), c) != Store::Result::kOk || !c) return;
        if (s.finish(c->lease, RunStateCode::kDone, 1, "summary", "", 1.0, 0, "t,x\n0,0\n") == Store::Result::kOk)
          ++done[static_cast<std::size_t>(t)];
      }
    });
  for (auto& t : ts) t.join();
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  long n = 0;
  for (long d : done) n += d;
  return static_cast<double>(n) / secs;
}

void measure(const char* name, Store& s, int runs, int threads) {
  const auto l1 = inserts(s, "a", runs, 1);
  const auto lt = inserts(s, "b", runs, threads);
  const double c1 = claims(s, 1);  // the 2 x runs just inserted
  std::printf("%-22s insert p50 %.3f ms p99 %.3f ms (1 thread); p50 %.3f ms p99 %.3f ms (%d threads); ", name,
              quantile(l1, 0.5), quantile(l1, 0.99), quantile(lt, 0.5), quantile(lt, 0.99), threads);
  inserts(s, "c", runs, threads);
  const double ct = claims(s, threads);
  std::printf("claim+finish %.0f runs/s (1 worker), %.0f runs/s (%d workers)\n", c1, ct, threads);
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 1000, threads = 4;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--runs")) runs = std::max(10, std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--threads")) threads = std::max(1, std::atoi(argv[i + 1]));
  }
  const auto dir = std::filesystem::temp_directory_path() / ("capture_store_bench_" + std::to_string(::getpid()));
  for (auto sync : {Store::Sync::kNormal, Store::Sync::kFull}) {
    std::filesystem::remove_all(dir);
    std::string err;
    auto s = Store::open(dir.string(), sync, err);
    if (!s) {
      std::fprintf(stderr, "sqlite: %s\n", err.c_str());
      return 1;
    }
    measure(sync == Store::Sync::kNormal ? "sqlite --sync normal" : "sqlite --sync full", *s, runs, threads);
  }
  std::filesystem::remove_all(dir);
  std::string why;
  if (!capture::testing::PgCluster::available(why)) {
    std::printf("postgres: skipped (%s)\n", why.c_str());
    return 0;
  }
  capture::testing::PgCluster::Options o;
  o.fsync = true;
  capture::testing::PgCluster pg(o);
  if (!pg.start(why)) {
    std::fprintf(stderr, "postgres: %s\n", why.c_str());
    return 1;
  }
  StoreOptions so;
  so.uri = pg.create_database("bench", why);
  std::string err;
  auto s = open_store(so, err);
  if (!s) {
    std::fprintf(stderr, "postgres: %s\n", err.c_str());
    return 1;
  }
  measure("postgres (fsync on)", *s, runs, threads);
  return 0;
}
