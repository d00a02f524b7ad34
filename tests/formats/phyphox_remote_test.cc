// phyphox's remote-access answers as data: which buffers hold the sensors, the /get query, and the
// answer read into samples (cut to the shortest column, NaN skipped, nothing read twice).
#include "formats/phyphox_remote.h"

#include <gtest/gtest.h>

#include "formats/field_error.h"

namespace pedonav::formats {
namespace {

using nlohmann::json;

json buffers(std::initializer_list<const char*> names) {
  json list = json::array();
  for (const char* name : names) list.push_back({{"name", name}, {"size", 0}});
  return list;
}

const json kAccelerationWithG = {{"title", "Acceleration (with g)"},
                                 {"buffers", buffers({"accX", "accY", "accZ", "acc", "acc_time"})}};

TEST(PhyphoxRemoteTest, FindsTheBuffersOfPhyphoxsOwnExperimentsByName) {
  const PhyphoxChannels channels = phyphox_channels(kAccelerationWithG, {}, {});
  EXPECT_EQ(channels.title, "Acceleration (with g)");
  EXPECT_EQ(channels.accelerometer.x, "accX");
  EXPECT_EQ(channels.accelerometer.t, "acc_time");
  EXPECT_FALSE(channels.gyroscope);

  const json both = {{"title", "custom"},
                     {"buffers", buffers({"accX", "accY", "accZ", "acc_time", "gyrX", "gyrY",
                                          "gyrZ", "gyr_time"})}};
  const PhyphoxChannels with_gyroscope = phyphox_channels(both, {}, {});
  ASSERT_TRUE(with_gyroscope.gyroscope);
  EXPECT_EQ(with_gyroscope.gyroscope->z, "gyrZ");
  EXPECT_EQ(with_gyroscope.gyroscope->t, "gyr_time");
}

TEST(PhyphoxRemoteTest, PrefersTheSensorInputsOfTheConfig) {
  const json config = {
      {"title", "my walk"},
      {"buffers", buffers({"ax", "ay", "az", "ta", "wx", "wy", "wz", "tw"})},
      {"inputs",
       {{{"source", "accelerometer"},
         {"outputs", {{{"x", "ax"}}, {{"y", "ay"}}, {{"z", "az"}}, {{"t", "ta"}}}}},
        {{"source", "gyroscope"},
         {"outputs", {{{"x", "wx"}}, {{"y", "wy"}}, {{"z", "wz"}}, {{"t", "tw"}}}}}}}};
  const PhyphoxChannels channels = phyphox_channels(config, {}, {});
  EXPECT_EQ(channels.accelerometer.y, "ay");
  EXPECT_EQ(channels.accelerometer.t, "ta");
  ASSERT_TRUE(channels.gyroscope);
  EXPECT_EQ(channels.gyroscope->x, "wx");
}

TEST(PhyphoxRemoteTest, OverridesAreCheckedAgainstTheBuffers) {
  const std::optional<PhyphoxBuffers> given = parse_phyphox_buffers("accX, accY,accZ,acc_time");
  ASSERT_TRUE(given);
  EXPECT_EQ(given->y, "accY");
  EXPECT_FALSE(parse_phyphox_buffers("accX,accY,accZ"));
  EXPECT_FALSE(parse_phyphox_buffers("accX,,accZ,acc_time"));

  const auto missing = parse_phyphox_buffers("gyrX,gyrY,gyrZ,gyr_time");
  try {
    phyphox_channels(kAccelerationWithG, {}, missing);
    FAIL() << "a buffer the experiment does not have was accepted";
  } catch (const FieldError& error) {
    EXPECT_EQ(error.pointer(), "/buffers");
    EXPECT_NE(error.reason().find("no buffer 'gyrX' for the gyroscope"), std::string::npos);
  }
}

TEST(PhyphoxRemoteTest, MarksLinearAccelerationAndRefusesExperimentsWithoutAnAccelerometer) {
  const json without_g = {{"title", "Acceleration (without g)"},
                          {"buffers", buffers({"accX", "accY", "accZ", "acc", "acc_time"})}};
  const PhyphoxChannels titled = phyphox_channels(without_g, {}, {});
  EXPECT_TRUE(titled.linear);
  EXPECT_EQ(titled.accelerometer.x, "accX");
  EXPECT_FALSE(phyphox_channels(kAccelerationWithG, {}, {}).linear);
  const json lin = {{"title", "custom"},
                    {"buffers", buffers({"linX", "linY", "linZ", "lin_time"})}};
  EXPECT_TRUE(phyphox_channels(lin, {}, {}).linear);
  EXPECT_EQ(phyphox_channels(lin, {}, {}).accelerometer.t, "lin_time");

  const json light = {{"title", "Light"}, {"buffers", buffers({"illum", "illum_time"})}};
  try {
    phyphox_channels(light, {}, {});
    FAIL() << "an experiment without an accelerometer was accepted";
  } catch (const FieldError& error) {
    EXPECT_EQ(error.pointer(), "/buffers");
    EXPECT_NE(error.reason().find("no accelerometer"), std::string::npos);
  }
  EXPECT_THROW(phyphox_channels(json::array(), {}, {}), FieldError);
}

TEST(PhyphoxRemoteTest, AsksForWhatCameAfterTheCursor) {
  const PhyphoxChannels channels = phyphox_channels(
      {{"buffers",
        buffers({"accX", "accY", "accZ", "acc_time", "gyrX", "gyrY", "gyrZ", "gyr_time"})}},
      {}, {});
  EXPECT_EQ(phyphox_get_target(channels, {}),
            "/get?accX=full%7Cacc_time&accY=full%7Cacc_time&accZ=full%7Cacc_time&acc_time=full"
            "&gyrX=full%7Cgyr_time&gyrY=full%7Cgyr_time&gyrZ=full%7Cgyr_time&gyr_time=full");
  const std::string target = phyphox_get_target(channels, {12.5, 12.25});
  EXPECT_NE(target.find("accX=12.5%7Cacc_time&"), std::string::npos) << target;
  EXPECT_NE(target.find("&gyr_time=12.25"), std::string::npos) << target;
}

TEST(PhyphoxRemoteTest, ReadsAnAnswerCutToItsShortestColumn) {
  const PhyphoxChannels channels = phyphox_channels(kAccelerationWithG, {}, {});
  const json answer = {
      {"buffer",
       {{"accX", {{"buffer", {0.1, 0.2, nullptr, 0.4, 0.5}}}},  // one ahead of the others
        {"accY", {{"buffer", {1.0, 1.1, 1.2, 1.3}}}},
        {"accZ", {{"buffer", {9.7, 9.8, 9.9, 9.6}}}},
        {"acc_time", {{"buffer", {1.0, 1.01, 1.02, 1.03}}}}}},
      {"status", {{"session", "ab12"}, {"measuring", true}}}};
  // The threshold may be inclusive: the sample at the cursor itself is not read again.
  const PhyphoxReading reading = read_phyphox_get(answer, channels, {1.0, {}});
  ASSERT_EQ(reading.accelerometer.size(), 2u);  // 1.01, and 1.03 (1.02 has a NaN)
  EXPECT_EQ(reading.accelerometer[0].t_ns, 1'010'000'000);
  EXPECT_EQ(reading.accelerometer[0].value.x(), 0.2);
  EXPECT_EQ(reading.accelerometer[1].t_ns, 1'030'000'000);
  EXPECT_EQ(reading.accelerometer[1].value.z(), 9.6);
  EXPECT_EQ(reading.accelerometer[1].sensor, core::Sensor::kAccelerometer);
  EXPECT_EQ(reading.skipped, 1u);
  EXPECT_EQ(reading.next.accelerometer_after_s, 1.03);  // accX's fifth value comes next time
  EXPECT_TRUE(reading.measuring);
  EXPECT_EQ(reading.session, "ab12");
}

TEST(PhyphoxRemoteTest, NamesTheValueThatIsNotPhyphoxs) {
  const PhyphoxChannels channels = phyphox_channels(kAccelerationWithG, {}, {});
  const json answer = {{"buffer",
                        {{"accX", {{"buffer", {0.1, "x"}}}},
                         {"accY", {{"buffer", {1.0, 1.1}}}},
                         {"accZ", {{"buffer", {9.7, 9.8}}}},
                         {"acc_time", {{"buffer", {1.0, 1.01}}}}}}};
  try {
    read_phyphox_get(answer, channels, {});
    FAIL() << "a string value was accepted";
  } catch (const FieldError& error) {
    EXPECT_EQ(error.pointer(), "/buffer/accX/buffer/1");
  }
  EXPECT_THROW(read_phyphox_get({{"buffer", json::object()}}, channels, {}), FieldError);
}

}  // namespace
}  // namespace pedonav::formats
