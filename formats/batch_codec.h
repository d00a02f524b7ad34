#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/sample.h"

namespace pedonav::formats {

// A client batch, validated: {"seq": 0, "accelerometer": [[t_ns, x, y, z], ...],
// "gyroscope": [...], "magnetometer": [...]} with t_ns integer nanoseconds on the phone's sensor
// clock and values in canonical units (core/sample.h). Within a sensor timestamps must not
// decrease; a repeated timestamp keeps the first sample.
// The range of a batch's "seq": JavaScript's safe integers, so that a browser client counts
// exactly. A gap in the sequence costs nothing to track, whatever its size.
inline constexpr std::int64_t kMaxBatchSeq = (std::int64_t{1} << 53) - 1;

struct ParsedBatch {
  std::int64_t seq = 0;
  std::vector<core::Sample> samples;  // sensor by sensor, each in time order
  std::size_t duplicates = 0;         // repeated timestamps dropped
  std::array<std::size_t, core::kSensorCount> counts{};
  std::array<std::int64_t, core::kSensorCount> first_t_ns{};
};

// How a batch body is encoded: JSON, or the same document as MessagePack or CBOR (smaller and
// cheaper to write on a phone). All three go through one SAX reader, so the same document gives
// the same samples, bit for bit, and the same errors with the same pointers.
enum class BatchEncoding { kJson, kMessagePack, kCbor };

// Parses the body straight into samples with nlohmann's SAX interface (no document is built: a
// batch of a few hundred samples would otherwise cost thousands of allocations). Throws
// FieldError (with the JSON pointer) for a wrong shape, type, non-finite value, unknown or
// repeated sensor, or a timestamp going backwards; of kind kMalformed for a body that is not
// well-formed in its encoding, of kind kTooLarge beyond max_samples. Without require_seq, "seq" is
// not expected (a still recording).
ParsedBatch parse_batch(std::string_view body, std::size_t max_samples, bool require_seq = true,
                        BatchEncoding encoding = BatchEncoding::kJson);

// The stored form of a batch: 33 bytes per sample (int64 t_ns, uint8 sensor, 3 × float64), little
// endian. unpack throws std::runtime_error on a payload that is not a whole number of samples.
std::string pack_samples(const std::vector<core::Sample>& samples);
std::vector<core::Sample> unpack_samples(std::string_view payload);

}  // namespace pedonav::formats
