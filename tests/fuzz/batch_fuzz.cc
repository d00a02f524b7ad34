// The batch parser (formats/batch_codec.h), with and without a required seq, the input read as
// JSON, MessagePack and CBOR, and the stored form of what it accepts, which must give back the same
// samples bit for bit.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string_view>
#include <vector>

#include "formats/batch_codec.h"
#include "formats/field_error.h"
#include "tests/fuzz/fuzz_checks.h"

namespace pedonav::fuzz {
namespace {

constexpr std::size_t kMaxSamples = 50'000;  // the service's default (service::ServiceLimits)

void parse(std::string_view body, bool require_seq, formats::BatchEncoding encoding) {
  try {
    const formats::ParsedBatch batch =
        formats::parse_batch(body, kMaxSamples, require_seq, encoding);
    check_stream(batch.samples);
    std::size_t total = 0;
    for (const std::size_t count : batch.counts) total += count;
    require(total == batch.samples.size(), "counts do not add up to the samples");
    require(batch.seq >= 0, "negative seq");
    const std::vector<core::Sample> unpacked =
        formats::unpack_samples(formats::pack_samples(batch.samples));
    require(unpacked.size() == batch.samples.size(), "pack/unpack changed the sample count");
    for (std::size_t i = 0; i < unpacked.size(); ++i) {
      const core::Sample& a = unpacked[i];
      const core::Sample& b = batch.samples[i];
      require(a.t_ns == b.t_ns && a.sensor == b.sensor &&
                  std::memcmp(a.value.data(), b.value.data(), sizeof(double) * 3) == 0,
              "pack/unpack changed a sample");
    }
  } catch (const formats::FieldError&) {  // invalid, malformed or too large: 422, 400, 413
  } catch (const nlohmann::json::parse_error&) {
  } catch (const nlohmann::json::out_of_range& error) {
    require(error.id == 406, "out_of_range other than a number overflow");  // the router's 400
  }
}

}  // namespace
}  // namespace pedonav::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view body(reinterpret_cast<const char*>(data), size);
  using pedonav::formats::BatchEncoding;
  for (const BatchEncoding encoding :
       {BatchEncoding::kJson, BatchEncoding::kMessagePack, BatchEncoding::kCbor}) {
    pedonav::fuzz::parse(body, true, encoding);
    pedonav::fuzz::parse(body, false, encoding);
  }
  return 0;
}
