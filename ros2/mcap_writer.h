// An MCAP writer (https://mcap.dev/spec, format version 0), written against
// the published specification: no MCAP library is packaged for Debian; the
// npm reader @mcap/core judges the files in tests/mcap/check.mjs.
//
// File layout:
//   Magic, Header(profile, library),
//   data section: Metadata records (as added) and uncompressed Chunks, each
//     holding the Schema and Channel records before their first Message and
//     followed by one Message Index per channel in it (ascending channel id),
//   Data End (CRC32 of every byte from the file's first byte to the end of the
//     record before Data End),
//   summary section: Schemas, Channels, Statistics, Metadata Indexes, Chunk
//     Indexes (grouped by opcode), one Summary Offset per group,
//   Footer (summary CRC32: from the summary's first byte through the footer's
//     summary_offset_start field), Magic.
// Chunks: uncompressed ("" compression), with the CRC32 of their records.
// Deterministic: the same calls give the same bytes (no clock, no randomness).
// The whole file is built in memory (bytes()); a run's file is a few MB.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace capture::ros2 {

/// CRC-32 (ISO-HDLC / zlib: reflected polynomial 0xEDB88320, initial and final
/// xor 0xFFFFFFFF), the CRC of MCAP. Incremental: crc32(b, nb, crc32(a, na)) is
/// the CRC of a followed by b.
std::uint32_t crc32(const void* data, std::size_t n, std::uint32_t crc = 0);

/// MCAP opcodes used here.
enum class McapOp : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// The 8 magic bytes that open and close an MCAP file.
inline constexpr char kMcapMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

using KeyValues = std::vector<std::pair<std::string, std::string>>;

class McapWriter {
 public:
  struct Options {
    std::string profile = "ros2";
    std::string library = "capture ros2/mcap_writer";
    /// [bytes] a chunk is closed once its records reach this size.
    std::size_t chunk_size = 1 << 20;
    /// [bytes] the expected file size, reserved up front (0: grow as needed).
    std::size_t reserve = 0;
  };
  McapWriter();
  explicit McapWriter(Options options);

  /// A schema; returns its id (1, 2, ...).
  std::uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data);
  /// A channel on a schema (0: none); returns its id (0, 1, ...). Metadata keys
  /// are written in the given order (give each key once).
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                            const KeyValues& metadata = {});
  /// A message on a channel; times [ns]. Messages should come in log_time order.
  void add_message(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time, std::uint64_t publish_time,
                   const std::uint8_t* data, std::size_t size);
  void add_message(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time,
                   const std::vector<std::uint8_t>& data) {
    add_message(channel_id, sequence, log_time, log_time, data.data(), data.size());
  }
  /// A Metadata record (data section, outside chunks) and its index.
  void add_metadata(const std::string& name, const KeyValues& metadata);
  /// Closes the file: the last chunk, Data End, the summary, the footer.
  /// Returns the whole file. Nothing can be added afterwards.
  const std::string& finish();
  const std::string& bytes() const { return out_; }
  /// After finish(): the file, moved out (the writer is left empty).
  std::string take() { return std::move(out_); }

 private:
  struct Schema {
    std::string name, encoding, data;
  };
  struct Channel {
    std::uint16_t schema_id;
    std::string topic, encoding;
    KeyValues metadata;
  };
  struct ChunkIndex {
    std::uint64_t start_time, end_time, offset, length, message_index_length, records_size;
    std::vector<std::pair<std::uint16_t, std::uint64_t>> message_index_offsets;
  };
  void close_chunk();
  void schema_record(std::string& to, std::uint16_t id) const;
  void channel_record(std::string& to, std::uint16_t id) const;

  Options opt_;
  std::string out_;  ///< the file so far
  bool finished_ = false;
  std::vector<Schema> schemas_;    ///< id - 1
  std::vector<Channel> channels_;  ///< id
  std::vector<bool> schema_written_, channel_written_;
  // the open chunk
  std::string chunk_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  bool chunk_has_messages_ = false;
  std::vector<std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;  ///< per channel: (log_time, offset)
  // summary
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<std::pair<std::string, std::pair<std::uint64_t, std::uint64_t>>> metadata_indexes_;  ///< name, (offset, length)
  std::uint64_t message_count_ = 0, message_start_ = 0, message_end_ = 0;
  std::vector<std::uint64_t> channel_counts_;
};

}  // namespace capture::ros2
