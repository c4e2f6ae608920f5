// Where the run loop's live output goes. The run manager is given a
// LivePublisher; the DDS implementation is one, a null one serves tests and
// --dds-domain -1.
#pragma once

#include <memory>
#include <string>

#include "capture/v1/service.pb.h"
#include "core/planar/simulator.h"

namespace capture::server {

class LivePublisher {
 public:
  virtual ~LivePublisher() = default;
  /// A state sample (called already decimated to the publish rate).
  virtual void publish_state(const std::string& run_id, const Sample& s) = 0;
  /// A lifecycle update (reliable, latest kept per run for late joiners).
  virtual void publish_update(const v1::RunUpdate& u) = 0;
};

class NullPublisher : public LivePublisher {
 public:
  void publish_state(const std::string&, const Sample&) override {}
  void publish_update(const v1::RunUpdate&) override {}
};

struct DdsOptions {
  int domain = 0;
  std::string config_xml;      ///< empty: the loopback default
  bool state_reliable = false;
};

/// Cyclone DDS writers for capture_v1_RunState and capture_v1_RunEvent.
std::unique_ptr<LivePublisher> make_dds_publisher(const DdsOptions& opt, std::string& error);

}  // namespace capture::server
