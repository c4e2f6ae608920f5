#include "server/stored_text.h"

#include "text/utf8.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/unknown_field_set.h>

namespace capture::server {
namespace pb = google::protobuf;

namespace {

/// The wire form `set` of a message of type `d` with its strings repaired
/// (nested messages recursively); fields the descriptor does not know stay.
void repair_wire(const pb::Descriptor* d, pb::UnknownFieldSet& set, int depth) {
  if (depth > 64) return;  // the store's messages nest a few levels; protobuf's own limit is 100
  for (int i = 0; i < set.field_count(); ++i) {
    pb::UnknownField* u = set.mutable_field(i);
    if (u->type() != pb::UnknownField::TYPE_LENGTH_DELIMITED) continue;
    const pb::FieldDescriptor* f = d->FindFieldByNumber(u->number());
    if (f == nullptr) continue;
    if (f->type() == pb::FieldDescriptor::TYPE_STRING) {
      if (text::invalid_utf8_at(u->length_delimited()) != std::string::npos)
        *u->mutable_length_delimited() = text::repair_utf8(u->length_delimited());
    } else if (f->type() == pb::FieldDescriptor::TYPE_MESSAGE) {
      pb::UnknownFieldSet inner;
      if (!inner.ParseFromString(u->length_delimited())) continue;
      repair_wire(f->message_type(), inner, depth + 1);
      std::string bytes;
      inner.SerializeToString(&bytes);
      *u->mutable_length_delimited() = std::move(bytes);
    }
  }
}

}  // namespace

bool parse_stored(const std::string& bytes, pb::Message& out) {
  // protobuf verifies every string of these (proto3) messages as it parses: a message it parses is text.
  if (out.ParseFromString(bytes)) return true;
  pb::UnknownFieldSet set;
  if (!set.ParseFromString(bytes)) return false;
  repair_wire(out.GetDescriptor(), set, 0);
  std::string repaired;
  set.SerializeToString(&repaired);
  return out.ParseFromString(repaired);
}

}  // namespace capture::server
