// Text read back from the run store, made fit for a protobuf `string`.
//
// A store may hold bytes that are not UTF-8 (written by an older server
// before names were checked). protobuf refuses such a message on parse and
// serialises it anyway, so one bad row would make ListRuns and GetRun
// undecodable for every client. What a client receives is repaired: each byte
// that starts no UTF-8 sequence becomes U+FFFD. The stored bytes are kept.
// A stored message goes through parse_stored; a text column of a row that a
// core failure text filled (a run's `failure`) through text::repair_utf8.
#pragma once

#include <google/protobuf/message.h>

#include <string>

namespace capture::server {

/// Parses stored bytes into `out`. When the bytes hold a string that is not
/// UTF-8 (protobuf refuses the message), the strings are repaired on the
/// wire first and the parse repeated. False only for bytes that are no
/// message of that type at all.
bool parse_stored(const std::string& bytes, google::protobuf::Message& out);

}  // namespace capture::server
