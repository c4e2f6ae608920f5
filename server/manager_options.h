// The run manager's options (capture-server's flags), which every part of
// the run path reads: admission, the source of work, the runner, sweeps.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <string>

namespace capture::server {

struct ManagerOptions {
  int workers = 1;               ///< simulation threads
  int max_queue = 64;            ///< queued (not yet running) runs
  double publish_rate = 50.0;    ///< [Hz] DDS state samples per run; 0: every step
  double drain_timeout = 10.0;   ///< [s] on shutdown, wait this long for runs in flight
  int chunk_rows = 1000;         ///< trajectory rows per stored chunk
  double max_run_seconds = 3600; ///< [s] wall-clock budget of one run; past it the run ends FAILED
  int worker_nice = 10;          ///< nice value of the simulation threads (API threads stay at 0)
  /// [bytes] stored trajectory of one run, as io::estimated_run_bytes bounds it;
  /// at most the validation cap (io::Limits::kMaxRunBytes).
  double max_run_bytes = 256.0 * 1024 * 1024;
  /// [bytes] disk budget: a submission is refused (RESOURCE_EXHAUSTED) unless the
  /// data dir's free space covers its estimate, those of the runs queued and
  /// running, and this margin (SQLite's WAL and the runs table). < 0: no check.
  double min_free_bytes = 64.0 * 1024 * 1024;
  std::size_t watch_buffer_bytes = 256 << 10;  ///< [B] queued per WatchRun stream; past it samples are shed
  // Replica mode: a store shared by several servers (PostgreSQL; docs/replicas.md).
  /// Workers claim runs from the store under a lease instead of the in-memory
  /// queue; nothing is recovered at start (expired leases are claimed instead).
  bool shared_store = false;
  std::string replica_id;       ///< who holds the leases (--replica-id; default host:pid)
  double lease_seconds = 10.0;  ///< [s] lease ttl; renewed every third of it
  double poll_seconds = 0.05;   ///< [s] an idle worker asks the store for work this often (submissions here wake it)
  double watch_poll_seconds = 0.1;  ///< [s] WatchRun/WatchSweep of work on other replicas: store polled this often
};

/// A period of the options [s] as a wait: whole milliseconds, at least one.
inline std::chrono::milliseconds ms_of(double seconds) {
  return std::chrono::milliseconds(std::max<long>(1, std::lround(seconds * 1000.0)));
}

}  // namespace capture::server
