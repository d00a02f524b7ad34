// Device profiles over a real SQLite file: fields stored at the same time by different requests
// all stay, and a session keeps the profile values it was resolved with.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <latch>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "core/simulator.h"
#include "formats/field_error.h"
#include "service/session_service.h"
#include "storage/store.h"
#include "tests/service/walk_batches.h"

namespace pedonav::service {
namespace {

using nlohmann::json;

class DeviceProfilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("pedonav_devices_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    store_ = storage::open_sqlite_store((dir_ / "test.db").string());
    sessions_ = std::make_unique<SessionService>(*store_, ServiceLimits{},
                                                 [] { return 1'700'000'000'000; });
  }
  void TearDown() override {
    sessions_.reset();
    store_.reset();
    std::filesystem::remove_all(dir_);
  }
  // A session of device "phone" fed the simulated corridor walk and ended.
  std::string walked_session(const json& settings = json::object()) {
    const std::string id =
        sessions_
            ->create_session("alice", {{"device_id", "phone"}, {"settings", settings}},
                             std::nullopt)
            .session.id;
    for (const std::string& batch : batches_) sessions_->ingest_batch("alice", id, batch);
    sessions_->end_session("alice", id);
    return id;
  }
  static json calibration_with_gyro_bias(double bias_x) {
    return {{"gyroscope", {{"scale", {1.0, 1.0, 1.0}}, {"bias", {bias_x, 0.0, 0.0}}}}};
  }

  std::filesystem::path dir_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<SessionService> sessions_;
  const std::vector<std::string> batches_ =
      one_second_batches(core::simulate_walk(core::corridor_scenario()));
};

// PUT /calibration and POST /step-length for the same device at once: each round both values are
// the ones of that round (a read, modify and write of the whole profile lost one of them).
TEST_F(DeviceProfilesTest, CalibrationAndStepLengthStoredAtOnceBothStay) {
  const std::string id = walked_session();
  const std::uint64_t steps = sessions_->get_session("alice", id).result.engine.steps;
  ASSERT_GT(steps, 50u);
  constexpr int kRounds = 200;
  int lost = 0;
  for (int round = 1; round <= kRounds; ++round) {
    const double bias_x = 0.001 * round;
    const double distance_m = 50.0 + round;
    std::latch start(2);
    std::thread calibrate([&] {
      start.arrive_and_wait();
      sessions_->put_device_calibration("alice", "phone", calibration_with_gyro_bias(bias_x));
    });
    std::thread walk([&] {
      start.arrive_and_wait();
      sessions_->calibrate_step_length("alice", id, {{"distance_m", distance_m}, {"store", true}});
    });
    calibrate.join();
    walk.join();
    const DeviceProfile profile = sessions_->get_device("alice", "phone");
    const bool both = profile.step_length_m == distance_m / static_cast<double>(steps) &&
                      profile.calibration && profile.calibration->gyroscope.bias.x() == bias_x;
    if (!both) ++lost;
  }
  EXPECT_EQ(lost, 0) << "of " << kRounds << " rounds";
}

// A PATCH that names only the anchor keeps the step length model the session ran with, though
// another session stored a length for the device since; "device_profile": "refresh" takes it.
TEST_F(DeviceProfilesTest, PatchKeepsTheProfileTheSessionWasResolvedWithUnlessRefreshed) {
  store_->put_device_calibration("alice", "phone", R"({"gyroscope":{"bias":[0.01,0,0]}})", 1);
  const std::string id = walked_session();
  const SessionInfo before = sessions_->get_session("alice", id);
  ASSERT_EQ(before.settings.step_length_source, "default");
  ASSERT_EQ(before.settings.calibration_source, "device");
  const std::string other = walked_session();
  sessions_->calibrate_step_length("alice", other, {{"distance_m", 40.0}, {"store", true}});
  sessions_->put_device_calibration("alice", "phone", calibration_with_gyro_bias(0.02));

  const json anchor = {{"settings", {{"anchor", {{"lat_deg", 52.0}, {"lon_deg", 13.0}}}}}};
  const SessionInfo kept = sessions_->reprocess("alice", id, anchor);
  EXPECT_EQ(kept.settings.step_length_source, "default");
  EXPECT_EQ(kept.settings.pipeline().step_length_model,
            before.settings.pipeline().step_length_model);
  EXPECT_EQ(kept.settings.calibration.gyroscope.bias.x(), 0.01);
  EXPECT_EQ(kept.result.engine.distance_m, before.result.engine.distance_m);
  // A null returns step_length_m to what the session's profile gave it: nothing, the default.
  const SessionInfo set =
      sessions_->reprocess("alice", id, {{"settings", {{"step_length_m", 0.9}}}});
  EXPECT_EQ(set.settings.step_length_source, "settings");
  const SessionInfo unset =
      sessions_->reprocess("alice", id, {{"settings", {{"step_length_m", nullptr}}}});
  EXPECT_EQ(unset.settings.step_length_source, "default");
  // Kept across a restart: the stored settings carry the profile.
  sessions_ =
      std::make_unique<SessionService>(*store_, ServiceLimits{}, [] { return 1'700'000'000'000; });
  EXPECT_EQ(sessions_->reprocess("alice", id, anchor).settings.step_length_source, "default");

  const SessionInfo refreshed = sessions_->reprocess(
      "alice", id, {{"settings", json::object()}, {"device_profile", "refresh"}});
  EXPECT_EQ(refreshed.settings.step_length_source, "device");
  EXPECT_EQ(refreshed.settings.step_length_m,
            40.0 / static_cast<double>(sessions_->get_session("alice", other).result.engine.steps));
  EXPECT_EQ(refreshed.settings.calibration.gyroscope.bias.x(), 0.02);
  EXPECT_NE(refreshed.result.engine.distance_m, before.result.engine.distance_m);
  try {
    sessions_->reprocess("alice", id, {{"settings", json::object()}, {"device_profile", "now"}});
    ADD_FAILURE() << "accepted device_profile \"now\"";
  } catch (const formats::FieldError& error) {
    EXPECT_EQ(error.pointer(), "/device_profile");
  }
}

// Settings stored before the profile was kept with them: the values the session used from the
// device are its profile (what it did not use is unknown, so the defaults stay).
TEST_F(DeviceProfilesTest, SettingsStoredWithoutTheProfileTakeItFromTheValuesUsed) {
  const ResolvedSettings resolved = resolve_settings({}, 0.8, std::nullopt);
  json stored = resolved_to_json(resolved);
  ASSERT_TRUE(stored.contains("device_profile"));
  EXPECT_EQ(resolved_from_json(stored).device_step_length_m, 0.8);
  stored.erase("device_profile");
  const ResolvedSettings old = resolved_from_json(stored);
  EXPECT_EQ(old.device_step_length_m, 0.8);
  EXPECT_FALSE(old.device_calibration.has_value());
}

}  // namespace
}  // namespace pedonav::service
