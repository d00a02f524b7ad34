#include "formats/sensorlogger_push.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "formats/field_error.h"
#include "tests/formats/sensorlogger_readings.h"

namespace pedonav::formats {
namespace {

using nlohmann::json;

json message(json payload) {
  return {{"messageId", 17},
          {"sessionId", "6f1c1c5e"},
          {"deviceId", "2b8e7a3c"},
          {"payload", std::move(payload)}};
}

json reading(const std::string& name, std::int64_t time, json values) {
  return {{"name", name}, {"time", time}, {"values", std::move(values)}};
}

std::string field_error(const json& body, PushPlatform platform = PushPlatform::kDetect) {
  try {
    parse_sensorlogger_message(body.dump(), platform);
  } catch (const FieldError& error) {
    return error.what();
  }
  ADD_FAILURE() << "expected a FieldError for " << body.dump();
  return "";
}

TEST(SensorLoggerPushTest, IosShapeAddsGravityAndUndoesTheSignsFromOrientation) {
  // Lying face up: Android's accelerometer reads +9.81 on z; iOS's reads the opposite.
  const std::int64_t t = testing::kSensorLoggerEpochNs;
  const json body = message({
      reading("accelerometer", t, {{"x", -0.1}, {"y", 0.0}, {"z", -0.2}}),
      reading("gravity", t, {{"x", 0.0}, {"y", 0.0}, {"z", -9.81}}),
      reading("orientation", t, {{"qw", 1.0}, {"qx", 0.0}, {"qy", 0.0}, {"qz", 0.0}}),
      reading("gyroscope", t + 5, {{"x", 0.01}, {"y", 0.02}, {"z", 0.03}}),
      reading("magnetometer", t, {{"magneticBearing", 12.0}}),  // not used
      reading("barometer", t, {{"pressure", 1013.0}}),
  });
  const SensorLoggerMessage parsed = parse_sensorlogger_message(body.dump(), PushPlatform::kDetect);
  EXPECT_EQ(parsed.message_id, 17);
  EXPECT_EQ(parsed.session_id, "6f1c1c5e");
  EXPECT_EQ(parsed.device_id, "2b8e7a3c");
  EXPECT_FALSE(parsed.test);
  ASSERT_EQ(parsed.samples.size(), 2U);
  EXPECT_EQ(parsed.samples[0].sensor, core::Sensor::kAccelerometer);
  EXPECT_EQ(parsed.samples[0].t_ns, t);
  EXPECT_TRUE(parsed.samples[0].value.isApprox(Eigen::Vector3d(0.1, 0.0, 10.01)));
  EXPECT_EQ(parsed.samples[1].sensor, core::Sensor::kGyroscope);
  EXPECT_EQ(parsed.samples[1].value, Eigen::Vector3d(0.01, 0.02, 0.03));
  ASSERT_FALSE(parsed.notes.empty());
  EXPECT_NE(parsed.notes.back().find("iOS sign convention detected"), std::string::npos);

  // The user's word wins: ?platform=android keeps the signs.
  const SensorLoggerMessage android =
      parse_sensorlogger_message(body.dump(), PushPlatform::kAndroid);
  EXPECT_TRUE(android.samples[0].value.isApprox(Eigen::Vector3d(-0.1, 0.0, -10.01)));
}

TEST(SensorLoggerPushTest, AndroidShapeUsesTotalAccelerationAndGUnitsAreConverted) {
  const std::int64_t t = testing::kSensorLoggerEpochNs;
  const SensorLoggerMessage android = parse_sensorlogger_message(
      message({reading("accelerometer", t, {{"x", 5.0}, {"y", 5.0}, {"z", 5.0}}),
               reading("totalacceleration", t, {{"x", 0.5}, {"y", 0.0}, {"z", 9.8}})})
          .dump(),
      PushPlatform::kDetect);
  ASSERT_EQ(android.samples.size(), 1U);
  EXPECT_EQ(android.samples[0].value, Eigen::Vector3d(0.5, 0.0, 9.8));

  // Gravity of magnitude 1: the phone reports g; and a time sent as a double is tolerated.
  json in_g = message({reading("accelerometer", t, {{"x", 0.0}, {"y", 0.0}, {"z", 0.1}}),
                       reading("gravity", t, {{"x", 0.0}, {"y", 0.0}, {"z", 1.0}})});
  in_g["payload"][0]["time"] = static_cast<double>(t);
  in_g["payload"][1]["time"] = static_cast<double>(t);
  const SensorLoggerMessage converted =
      parse_sensorlogger_message(in_g.dump(), PushPlatform::kAndroid);
  ASSERT_EQ(converted.samples.size(), 1U);
  EXPECT_NEAR(converted.samples[0].value.z(), 1.1 * 9.80665, 1e-9);
  EXPECT_NEAR(static_cast<double>(converted.samples[0].t_ns), static_cast<double>(t), 512.0);
}

TEST(SensorLoggerPushTest, TheTestMessageCarriesNothing) {
  const SensorLoggerMessage test = parse_sensorlogger_message(
      message({{{"name", "test"}, {"time", 1}, {"values", json::object()}}}).dump(),
      PushPlatform::kDetect);
  EXPECT_TRUE(test.test);
  EXPECT_TRUE(test.samples.empty());
}

TEST(SensorLoggerPushTest, NamesWhatItCannotUseWithItsPointer) {
  const std::int64_t t = testing::kSensorLoggerEpochNs;
  EXPECT_NE(field_error(json::array()).find("expected a Sensor Logger message"), std::string::npos);
  json no_id = message(json::array());
  no_id.erase("messageId");
  EXPECT_NE(field_error(no_id).find("/messageId: required"), std::string::npos);
  json bad_session = message(json::array());
  bad_session["sessionId"] = "";
  EXPECT_NE(field_error(bad_session).find("/sessionId: required"), std::string::npos);
  EXPECT_NE(field_error(message(json::object())).find("/payload: required"), std::string::npos);
  EXPECT_NE(field_error(message({reading("gyroscope", t, {{"x", 1}, {"y", 2}, {"z", 3}}), 5}))
                .find("/payload/1: expected a reading"),
            std::string::npos);
  EXPECT_NE(field_error(message({{{"name", 7}, {"time", t}, {"values", json::object()}}}))
                .find("/payload/0: expected a reading"),
            std::string::npos);  // a name that is not a string (found by sensorlogger_push_fuzz)
  json no_time = message({reading("gyroscope", t, {{"x", 1}, {"y", 2}, {"z", 3}})});
  no_time["payload"][0]["time"] = "soon";
  EXPECT_NE(field_error(no_time).find("/payload/0/time: required; expected epoch nanoseconds"),
            std::string::npos);
  EXPECT_NE(field_error(message({reading("accelerometer", t, {{"x", 1}, {"y", 2}, {"z", 3}})}))
                .find("turn on Gravity"),
            std::string::npos);
  // Not JSON, and a number beyond a double (found by sensorlogger_push_fuzz).
  for (const char* body : {"{\"messageId\": 1,", "{\"messageId\": 1e999}"}) {
    try {
      parse_sensorlogger_message(body, PushPlatform::kDetect);
      ADD_FAILURE() << "accepted " << body;
    } catch (const FieldError& error) {
      EXPECT_EQ(error.kind(), FieldError::Kind::kMalformed) << body;
    }
  }
}

}  // namespace
}  // namespace pedonav::formats
