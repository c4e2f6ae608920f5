// Conversions between the server's own types (store records, the engines'
// samples) and the capture.v1 messages that the API and the live stream
// carry, and the API's resource names ("runs/{id}", "sweeps/{id}") with the
// statuses that a bad name or a failed store read answer.
#pragma once

#include <grpcpp/grpcpp.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "capture/v1/service.pb.h"
#include "server/publisher.h"
#include "server/store.h"

namespace capture::server {

/// Replies stay under the 4 MiB message limit (main.cpp), with room for gRPC's framing.
inline constexpr std::size_t kMaxReplyBytes = (4u << 20) - (64u << 10);

v1::Run::State state_proto(RunStateCode s);
/// DONE, FAILED or CANCELLED: the run has ended for good.
bool is_terminal(v1::Run::State s);

/// "runs/{id}" -> id; false if malformed.
bool parse_run_name(const std::string& name, std::string& id);
/// "sweeps/{id}" -> id; false if malformed.
bool parse_sweep_name(const std::string& name, std::string& id);
/// INVALID_ARGUMENT: `name` is not "runs/{id}".
grpc::Status bad_run_name(const std::string& name);
/// INVALID_ARGUMENT: `name` is not "sweeps/{id}".
grpc::Status bad_sweep_name(const std::string& name);
/// The run `name` could not be read from `store`: UNAVAILABLE while the
/// database is down (the detail goes to the log, never to a client), else NOT_FOUND.
grpc::Status store_failure(Store& store, const std::string& name);
/// page_size (0: 50, at most 1000) and page_token (a seq, from `call`) of a List call.
grpc::Status parse_page(int page_size, const std::string& page_token, const char* call, int& size, std::int64_t& before);

/// A List call's page from `rows` (the store read one more than `size`, to
/// tell whether a next page exists): at most `size` replies, each made by
/// `make` and handed to `add`, fewer rather than go over the message limit
/// (every page stays readable). Returns the next page's token ("" if none).
template <class Row, class Make, class Add>
std::string fill_page(const std::vector<Row>& rows, int size, Make make, Add add) {
  std::size_t taken = 0, bytes = 0;
  for (; taken < rows.size() && static_cast<int>(taken) < size; ++taken) {
    auto reply = make(rows[taken]);
    const std::size_t b = reply.ByteSizeLong() + 8;  // with its tag and length
    if (taken > 0 && bytes + b > kMaxReplyBytes) break;
    bytes += b;
    add(std::move(reply));
  }
  return taken < rows.size() ? std::to_string(rows[taken - 1].seq) : std::string();
}

/// A planar run's state at one step.
void to_proto(const std::string& run_id, const Sample& s, v1::StateSample& o);
/// A spatial run's trajectory row, its phase, and its bodies' world poses.
void to_proto(const std::string& run_id, const spatial::SpatialSample& s, Phase phase, const LinkFrames& frames,
              v1::StateSample& o);

/// A run summary in a reply carries at most this many bytes, so every reply that holds one
/// (GetRun, each ListRuns row, WatchRun's last update, GetRunResult's last message) stays
/// under the message limit whatever a stored row holds.
inline constexpr std::size_t kMaxSummaryReplyBytes = 1u << 20;

/// A stored run summary as replies carry it: its text repaired (parse_stored), "planar/1"
/// for rows of servers that knew only planar robots, and at most kMaxSummaryReplyBytes:
/// a larger one (stored before names had a length bound) leaves out its events, then its
/// warnings, its joint limit table and its joint names, until it fits, and says so in a
/// warning (the stored bytes are kept). False for bytes that are no summary.
bool read_summary(const std::string& bytes, v1::RunSummary& out);

/// The update that describes a stored run as it stands.
v1::RunUpdate stored_update(const RunRecord& r);
/// A stored run as the API answers it. `duration` [s]: its scenario's (0:
/// read from the stored scenario); `sim_time` [s]: how far it has come.
v1::Run run_proto(const RunRecord& r, double duration, double sim_time);

/// A sweep's sample counts (index: RunStateCode) into `o`: queued to
/// cancelled, progress, and its state (RUNNING once a sample has started or ended, else QUEUED).
void put_sweep_counts(const std::array<std::int64_t, 6>& n, std::int64_t samples, v1::SweepRun& o);
/// A stored sweep as the API answers it when nothing of it is in memory:
/// `counts` are its samples by state (Store::sweep_counts).
v1::SweepRun stored_sweep(const SweepRecord& r, const std::array<std::int64_t, 6>& counts);
/// What every answer about a sweep takes from its stored record: whether it
/// was cancelled, once it has ended its state, end time and statistics, and
/// (with_sweep) the Sweep itself.
void put_sweep_record(const SweepRecord& r, bool with_sweep, v1::SweepRun& o);

}  // namespace capture::server
