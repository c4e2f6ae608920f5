#include "ros2/mcap_writer.h"

#include <array>
#include <stdexcept>

namespace capture::ros2 {

namespace {

std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}

// Little-endian serialization (MCAP "Serialization").
void u8(std::string& o, std::uint8_t v) { o.push_back(static_cast<char>(v)); }
void u16(std::string& o, std::uint16_t v) {
  for (int i = 0; i < 2; ++i) o.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void u32(std::string& o, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) o.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void u64(std::string& o, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) o.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void str(std::string& o, const std::string& s) {
  u32(o, static_cast<std::uint32_t>(s.size()));
  o += s;
}
/// Map<string, string>: uint32 byte length, then key, value, key, value...
void map_ss(std::string& o, const KeyValues& kv) {
  std::string body;
  for (const auto& [k, v] : kv) {
    str(body, k);
    str(body, v);
  }
  u32(o, static_cast<std::uint32_t>(body.size()));
  o += body;
}
/// <opcode><uint64 content length><content>
void record(std::string& o, McapOp op, const std::string& content) {
  u8(o, static_cast<std::uint8_t>(op));
  u64(o, content.size());
  o += content;
}

}  // namespace

std::uint32_t crc32(const void* data, std::size_t n, std::uint32_t crc) {
  static const std::array<std::uint32_t, 256> table = make_crc_table();
  const auto* p = static_cast<const std::uint8_t*>(data);
  std::uint32_t c = crc ^ 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) c = table[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

McapWriter::McapWriter() : McapWriter(Options{}) {}

McapWriter::McapWriter(Options options) : opt_(std::move(options)) {
  chunk_.reserve(opt_.chunk_size + (opt_.chunk_size >> 4));
  out_.reserve(opt_.reserve);
  out_.append(kMcapMagic, sizeof kMcapMagic);
  std::string h;
  str(h, opt_.profile);
  str(h, opt_.library);
  record(out_, McapOp::kHeader, h);
}

std::uint16_t McapWriter::add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
  if (finished_) throw std::logic_error("McapWriter: add_schema after finish");
  if (schemas_.size() >= 0xFFFF) throw std::length_error("McapWriter: too many schemas");
  schemas_.push_back({name, encoding, data});
  schema_written_.push_back(false);
  return static_cast<std::uint16_t>(schemas_.size());
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema_id, const std::string& topic,
                                      const std::string& message_encoding, const KeyValues& metadata) {
  if (finished_) throw std::logic_error("McapWriter: add_channel after finish");
  if (schema_id > schemas_.size()) throw std::invalid_argument("McapWriter: unknown schema id " + std::to_string(schema_id));
  if (channels_.size() >= 0xFFFF) throw std::length_error("McapWriter: too many channels");
  channels_.push_back({schema_id, topic, message_encoding, metadata});
  channel_written_.push_back(false);
  channel_counts_.push_back(0);
  chunk_index_.emplace_back();
  return static_cast<std::uint16_t>(channels_.size() - 1);
}

void McapWriter::schema_record(std::string& to, std::uint16_t id) const {
  const Schema& s = schemas_[id - 1u];
  std::string c;
  u16(c, id);
  str(c, s.name);
  str(c, s.encoding);
  str(c, s.data);  // uint32 length-prefixed bytes
  record(to, McapOp::kSchema, c);
}

void McapWriter::channel_record(std::string& to, std::uint16_t id) const {
  const Channel& ch = channels_[id];
  std::string c;
  u16(c, id);
  u16(c, ch.schema_id);
  str(c, ch.topic);
  str(c, ch.encoding);
  map_ss(c, ch.metadata);
  record(to, McapOp::kChannel, c);
}

void McapWriter::add_message(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time,
                             std::uint64_t publish_time, const std::uint8_t* data, std::size_t size) {
  if (finished_) throw std::logic_error("McapWriter: add_message after finish");
  if (channel_id >= channels_.size()) throw std::invalid_argument("McapWriter: unknown channel id " + std::to_string(channel_id));
  if (!channel_written_[channel_id]) {  // Schema and Channel before the channel's first Message, in the chunk
    const std::uint16_t sid = channels_[channel_id].schema_id;
    if (sid != 0 && !schema_written_[sid - 1u]) {
      schema_record(chunk_, sid);
      schema_written_[sid - 1u] = true;
    }
    channel_record(chunk_, channel_id);
    channel_written_[channel_id] = true;
  }
  chunk_index_[channel_id].emplace_back(log_time, chunk_.size());
  u8(chunk_, static_cast<std::uint8_t>(McapOp::kMessage));
  u64(chunk_, 2 + 4 + 8 + 8 + size);
  u16(chunk_, channel_id);
  u32(chunk_, sequence);
  u64(chunk_, log_time);
  u64(chunk_, publish_time);
  chunk_.append(reinterpret_cast<const char*>(data), size);
  if (!chunk_has_messages_ || log_time < chunk_start_) chunk_start_ = log_time;
  if (!chunk_has_messages_ || log_time > chunk_end_) chunk_end_ = log_time;
  chunk_has_messages_ = true;
  if (message_count_ == 0 || log_time < message_start_) message_start_ = log_time;
  if (message_count_ == 0 || log_time > message_end_) message_end_ = log_time;
  ++message_count_;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= opt_.chunk_size) close_chunk();
}

void McapWriter::close_chunk() {
  if (chunk_.empty()) return;
  ChunkIndex ci{};
  ci.start_time = chunk_has_messages_ ? chunk_start_ : 0;
  ci.end_time = chunk_has_messages_ ? chunk_end_ : 0;
  ci.offset = out_.size();
  ci.records_size = chunk_.size();
  // The chunk's fields written in place (no copy of its records but the one into the file).
  u8(out_, static_cast<std::uint8_t>(McapOp::kChunk));
  u64(out_, 8 + 8 + 8 + 4 + 4 + 8 + chunk_.size());
  u64(out_, ci.start_time);
  u64(out_, ci.end_time);
  u64(out_, chunk_.size());                        // uncompressed_size
  u32(out_, crc32(chunk_.data(), chunk_.size()));  // uncompressed_crc
  str(out_, "");                                   // compression: none
  u64(out_, chunk_.size());                        // records: uint64 length-prefixed
  out_ += chunk_;
  ci.length = out_.size() - ci.offset;
  const std::uint64_t indexes_start = out_.size();
  for (std::size_t ch = 0; ch < chunk_index_.size(); ++ch) {
    auto& entries = chunk_index_[ch];
    if (entries.empty()) continue;
    ci.message_index_offsets.emplace_back(static_cast<std::uint16_t>(ch), out_.size());
    std::string m;
    u16(m, static_cast<std::uint16_t>(ch));
    u32(m, static_cast<std::uint32_t>(entries.size() * 16));  // Array<Tuple<Timestamp, uint64>>: byte length
    for (const auto& [t, off] : entries) {
      u64(m, t);
      u64(m, off);
    }
    record(out_, McapOp::kMessageIndex, m);
    entries.clear();
  }
  ci.message_index_length = out_.size() - indexes_start;
  chunk_indexes_.push_back(std::move(ci));
  chunk_.clear();  // keeps its capacity for the next chunk
  chunk_has_messages_ = false;
}

void McapWriter::add_metadata(const std::string& name, const KeyValues& metadata) {
  if (finished_) throw std::logic_error("McapWriter: add_metadata after finish");
  const std::uint64_t offset = out_.size();
  std::string c;
  str(c, name);
  map_ss(c, metadata);
  record(out_, McapOp::kMetadata, c);
  metadata_indexes_.push_back({name, {offset, out_.size() - offset}});
}

const std::string& McapWriter::finish() {
  if (finished_) return out_;
  close_chunk();
  {
    std::string c;
    u32(c, crc32(out_.data(), out_.size()));  // data_section_crc: from the file's first byte
    record(out_, McapOp::kDataEnd, c);
  }
  const std::uint64_t summary_start = out_.size();
  std::vector<std::pair<McapOp, std::pair<std::uint64_t, std::uint64_t>>> groups;  // opcode, (start, length)
  auto group = [&](McapOp op, auto&& write) {
    const std::uint64_t start = out_.size();
    write();
    if (out_.size() > start) groups.push_back({op, {start, out_.size() - start}});
  };
  group(McapOp::kSchema, [&] {
    for (std::size_t i = 0; i < schemas_.size(); ++i) schema_record(out_, static_cast<std::uint16_t>(i + 1));
  });
  group(McapOp::kChannel, [&] {
    for (std::size_t i = 0; i < channels_.size(); ++i) channel_record(out_, static_cast<std::uint16_t>(i));
  });
  group(McapOp::kStatistics, [&] {
    std::string c;
    u64(c, message_count_);
    u16(c, static_cast<std::uint16_t>(schemas_.size()));
    u32(c, static_cast<std::uint32_t>(channels_.size()));
    u32(c, 0);  // attachments
    u32(c, static_cast<std::uint32_t>(metadata_indexes_.size()));
    u32(c, static_cast<std::uint32_t>(chunk_indexes_.size()));
    u64(c, message_count_ ? message_start_ : 0);
    u64(c, message_count_ ? message_end_ : 0);
    std::string counts;
    for (std::size_t i = 0; i < channel_counts_.size(); ++i) {
      u16(counts, static_cast<std::uint16_t>(i));
      u64(counts, channel_counts_[i]);
    }
    u32(c, static_cast<std::uint32_t>(counts.size()));
    c += counts;
    record(out_, McapOp::kStatistics, c);
  });
  group(McapOp::kMetadataIndex, [&] {
    for (const auto& [name, where] : metadata_indexes_) {
      std::string c;
      u64(c, where.first);
      u64(c, where.second);
      str(c, name);
      record(out_, McapOp::kMetadataIndex, c);
    }
  });
  group(McapOp::kChunkIndex, [&] {
    for (const ChunkIndex& ci : chunk_indexes_) {
      std::string c;
      u64(c, ci.start_time);
      u64(c, ci.end_time);
      u64(c, ci.offset);
      u64(c, ci.length);
      std::string offsets;
      for (const auto& [ch, off] : ci.message_index_offsets) {
        u16(offsets, ch);
        u64(offsets, off);
      }
      u32(c, static_cast<std::uint32_t>(offsets.size()));
      c += offsets;
      u64(c, ci.message_index_length);
      str(c, "");              // compression
      u64(c, ci.records_size);  // compressed_size (= uncompressed: none)
      u64(c, ci.records_size);  // uncompressed_size
      record(out_, McapOp::kChunkIndex, c);
    }
  });
  const std::uint64_t summary_offset_start = out_.size();
  for (const auto& [op, where] : groups) {
    std::string c;
    u8(c, static_cast<std::uint8_t>(op));
    u64(c, where.first);
    u64(c, where.second);
    record(out_, McapOp::kSummaryOffset, c);
  }
  // Footer: the summary CRC covers the summary, the summary offsets and the footer up to its CRC field.
  u8(out_, static_cast<std::uint8_t>(McapOp::kFooter));
  u64(out_, 8 + 8 + 4);
  u64(out_, summary_start);
  u64(out_, summary_offset_start);
  u32(out_, crc32(out_.data() + summary_start, out_.size() - summary_start));
  out_.append(kMcapMagic, sizeof kMcapMagic);
  finished_ = true;
  return out_;
}

}  // namespace capture::ros2
