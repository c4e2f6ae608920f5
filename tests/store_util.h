// What the store tests share (tests/test_store.cpp, tests/test_store_backends.cpp).
#pragma once

#include <string>

#include "server/store.h"

namespace capture::server::store_test {

/// A QUEUED run record; its scenario bytes hold a NUL (stored as bytes, not text).
inline RunRecord record(const std::string& id, const std::string& request_id = "", const std::string& owner = "local") {
  RunRecord r;
  r.id = id;
  r.request_id = request_id;
  r.scenario = std::string("scenario\0bytes-", 15) + id;
  r.scenario_name = "case";
  r.create_time_ns = 1;
  r.owner = owner;
  return r;
}

/// The run's stored trajectory, its chunks joined.
inline std::string trajectory_of(Store& s, const std::string& id) {
  std::string out;
  s.read_chunks(id, [&](const std::string& c) {
    out += c;
    return true;
  });
  return out;
}

}  // namespace capture::server::store_test
