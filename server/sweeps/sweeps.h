// Sweeps (campaigns) on the server: SubmitSweep, GetSweep, ListSweeps,
// CancelSweep, WatchSweep. A sweep is validated whole, stored with all its
// samples in one transaction, and its samples handed to the source of work
// as ordinary runs (tagged with the sweep id, point and solver); the
// tracker (server/sweeps/tracker.h) follows them to the sweep's end.
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>
#include <optional>
#include <string>

#include "capture/v1/service.pb.h"
#include "server/admission.h"
#include "server/fanout/fan_out.h"
#include "server/manager_options.h"
#include "server/store.h"
#include "server/sweeps/tracker.h"
#include "server/work/work_source.h"

namespace capture::server {

class Sweeps {
 public:
  Sweeps(Store& store, WorkSource& source, SweepTracker& tracker, Admission& admission, FanOut& fan,
         const ManagerOptions& opt)
      : store_(store), source_(source), tracker_(tracker), admission_(admission), fan_(fan), opt_(opt) {}

  /// Validates the whole sweep (every point's scenario), then stores it and
  /// all its samples in one transaction and queues them, or refuses it whole.
  grpc::Status submit(const v1::Sweep& sweep, const std::string& request_id, const std::string& owner,
                      v1::SweepRun* out);
  /// The token name that submitted a sweep (NOT_FOUND if none).
  grpc::Status owner(const std::string& name, std::string& owner);
  /// with_sweep: include the stored Sweep (GetSweep).
  grpc::Status get(const std::string& name, v1::SweepRun* out, bool with_sweep = true);
  grpc::Status list(const v1::ListSweepsRequest& req, v1::ListSweepsResponse* out);
  grpc::Status cancel(const std::string& name, v1::SweepRun* out);
  /// Subscribes to a sweep: `live` if it has not ended, else `final_sweep` is set.
  grpc::Status watch(const std::string& name, std::shared_ptr<LiveSweep>& live,
                     std::optional<v1::SweepRun>& final_sweep);

 private:
  Store& store_;
  WorkSource& source_;
  SweepTracker& tracker_;
  Admission& admission_;
  FanOut& fan_;
  const ManagerOptions opt_;
};

}  // namespace capture::server
