#include "formats/batch_codec.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/simulator.h"
#include "formats/field_error.h"

namespace pedonav::formats {
namespace {

TEST(BatchCodecTest, FastPathAndJsonLibraryReadTheSameSamples) {
  // The escaped key sends the body through nlohmann's SAX reader instead of the fast scanner.
  const std::string fast =
      R"({"seq": 3, "accelerometer": [[100, 0.5, -1e-3, 9.81], [200, 1E2, -0, 0.25]],)"
      R"( "gyroscope": [[150, 1, 2, 3]]})";
  std::string general = fast;
  general.replace(general.find("accelerometer"), 1, "\\u0061");
  const ParsedBatch a = parse_batch(fast, 100);
  const ParsedBatch b = parse_batch(general, 100);
  ASSERT_EQ(a.samples.size(), 3u);
  ASSERT_EQ(b.samples.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(a.samples[i].t_ns, b.samples[i].t_ns);
    EXPECT_EQ(a.samples[i].sensor, b.samples[i].sensor);
    EXPECT_EQ(a.samples[i].value, b.samples[i].value);
  }
  EXPECT_EQ(a.seq, 3);
  EXPECT_EQ(b.seq, 3);
  EXPECT_EQ(a.samples[1].value.x(), 100.0);
}

TEST(BatchCodecTest, NumbersFollowTheJsonGrammarOnEitherPath) {
  for (const std::string bad : {"01", "1.", ".5", "+1", "0x10", "1e", "nan", "inf", "--1"}) {
    const std::string body = R"({"seq": 0, "accelerometer": [[100, )" + bad + R"(, 0, 9.8]]})";
    try {
      parse_batch(body, 100);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const FieldError& error) {
      EXPECT_EQ(error.kind(), FieldError::Kind::kMalformed) << bad;  // a 400 over HTTP
    }
  }
}

TEST(BatchCodecTest, TimestampsBeyondTwoToTheSixtySecondAreRefusedOnEitherPath) {
  // Within ±2^62 ns any two timestamps are an int64 apart: the pipeline subtracts them.
  const std::string edge = std::to_string(core::kMaxAbsTimestampNs);
  EXPECT_EQ(parse_batch(R"({"seq": 0, "gyroscope": [[-)" + edge + "," + R"( 0, 0, 0], [)" + edge +
                            R"(, 0, 0, 0]]})",
                        100)
                .samples.size(),
            2U);
  const std::string beyond = std::to_string(core::kMaxAbsTimestampNs + 1);
  for (const std::string key : {"accelerometer", "\\u0061ccelerometer"}) {
    const std::string body =
        R"({"seq": 0, ")" + key + R"(": [[0, 0, 0, 9.8], [)" + beyond + R"(, 0, 0, 9.8]]})";
    try {
      parse_batch(body, 100);
      ADD_FAILURE() << "accepted " << body;
    } catch (const FieldError& error) {
      EXPECT_EQ(error.pointer(), "/accelerometer/1/0") << body;
      EXPECT_NE(error.reason().find("beyond ±2^62 ns"), std::string::npos);
    }
  }
}

// The binary encodings of one document, as a phone's MessagePack or CBOR library writes it.
std::string encode(const nlohmann::json& document, BatchEncoding encoding) {
  const std::vector<std::uint8_t> bytes = encoding == BatchEncoding::kMessagePack
                                              ? nlohmann::json::to_msgpack(document)
                                              : nlohmann::json::to_cbor(document);
  return {bytes.begin(), bytes.end()};
}

// A simulated walk's batch as JSON text, MessagePack and CBOR gives the same samples bit for bit.
TEST(BatchCodecTest, MessagePackAndCborGiveTheSamplesOfTheSameJsonBatch) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  nlohmann::json document = {{"seq", 7}};
  for (const std::vector<core::Sample>* sensor : {&walk.accelerometer, &walk.gyroscope}) {
    for (const core::Sample& sample : *sensor) {
      if (sample.t_ns > 2'000'000'000) break;
      document[std::string(core::sensor_name(sample.sensor))].push_back(
          {sample.t_ns, sample.value.x(), sample.value.y(), sample.value.z()});
    }
  }
  document["accelerometer"].push_back(document["accelerometer"].back());  // a repeated timestamp
  const ParsedBatch json = parse_batch(document.dump(), 10'000);
  ASSERT_GT(json.samples.size(), 200u);
  for (const BatchEncoding encoding : {BatchEncoding::kMessagePack, BatchEncoding::kCbor}) {
    const ParsedBatch binary = parse_batch(encode(document, encoding), 10'000, true, encoding);
    EXPECT_EQ(binary.seq, 7);
    EXPECT_EQ(binary.duplicates, 1u);
    EXPECT_EQ(binary.counts, json.counts);
    EXPECT_EQ(binary.first_t_ns, json.first_t_ns);
    ASSERT_EQ(binary.samples.size(), json.samples.size());
    EXPECT_EQ(pack_samples(binary.samples), pack_samples(json.samples));  // every bit
  }
}

TEST(BatchCodecTest, MalformedOrMisshapenBinaryBatchesAreRefusedLikeJson) {
  const nlohmann::json good = {{"seq", 0}, {"accelerometer", {{100, 0.5, 0.0, 9.8}}}};
  for (const auto& [encoding, name] : {std::pair{BatchEncoding::kMessagePack, "MessagePack"},
                                       std::pair{BatchEncoding::kCbor, "CBOR"}}) {
    std::string truncated = encode(good, encoding);
    truncated.pop_back();
    try {
      parse_batch(truncated, 100, true, encoding);
      ADD_FAILURE() << name << ": a truncated body was accepted";
    } catch (const FieldError& e) {
      EXPECT_EQ(e.kind(), FieldError::Kind::kMalformed) << name;
      EXPECT_EQ(e.reason().rfind(std::string("malformed ") + name, 0), 0u) << e.what();
    }
    nlohmann::json float_time = good;
    float_time["accelerometer"][0][0] = 100.5;
    try {
      parse_batch(encode(float_time, encoding), 100, true, encoding);
      ADD_FAILURE() << name << ": a fractional timestamp was accepted";
    } catch (const FieldError& e) {
      EXPECT_EQ(e.pointer(), "/accelerometer/0/0") << name;
      EXPECT_EQ(e.kind(), FieldError::Kind::kInvalid) << name;
    }
    EXPECT_THROW(parse_batch("", 100, true, encoding), FieldError);
  }
}

TEST(BatchCodecTest, PackedSamplesRoundTripExactly) {
  const core::SimulatedWalk walk = core::simulate_walk(core::corridor_scenario());
  const std::string payload = pack_samples(walk.gyroscope);
  EXPECT_EQ(payload.size(), walk.gyroscope.size() * 33);
  const std::vector<core::Sample> back = unpack_samples(payload);
  ASSERT_EQ(back.size(), walk.gyroscope.size());
  for (std::size_t i = 0; i < back.size(); ++i) {
    EXPECT_EQ(back[i].t_ns, walk.gyroscope[i].t_ns);
    EXPECT_EQ(back[i].sensor, core::Sensor::kGyroscope);
    EXPECT_EQ(back[i].value, walk.gyroscope[i].value);
  }
  EXPECT_THROW(unpack_samples(payload.substr(1)), std::runtime_error);
}

}  // namespace
}  // namespace pedonav::formats
