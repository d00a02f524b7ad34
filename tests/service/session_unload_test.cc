// Sessions leave memory when idle (ServiceLimits::unload_idle_ms) and come back by replay, and
// their latest steps, written a few at a time, reach the store: the service over a real SQLite
// file, with a wall clock and an idle (monotonic) clock that the test moves apart.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "core/simulator.h"
#include "service/session_service.h"
#include "storage/store.h"
#include "tests/service/walk_batches.h"

namespace pedonav::service {
namespace {

constexpr std::int64_t kIdleMs = 60'000;

class SessionUnloadTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("pedonav_unload_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    store_ = storage::open_sqlite_store((dir_ / "test.db").string());
    ServiceLimits limits;
    limits.unload_idle_ms = kIdleMs;
    sessions_ = std::make_unique<SessionService>(*store_, limits, wall_clock(), idle_clock());
  }
  void TearDown() override {
    sessions_.reset();
    store_.reset();
    std::filesystem::remove_all(dir_);
  }
  std::function<std::int64_t()> wall_clock() {
    return [this] { return wall_ms_.load(); };
  }
  std::function<std::int64_t()> idle_clock() {
    return [this] { return idle_ms_.load(); };
  }
  std::string create() {
    return sessions_->create_session("", nlohmann::json::object(), std::nullopt).session.id;
  }
  // Feeds batches from the first until at least 20 are in and some of the steps have no row yet;
  // returns how many were fed (all of them when that never happened).
  std::size_t feed_until_steps_behind(const std::string& id,
                                      const std::vector<std::string>& batches) {
    std::size_t fed = 0;
    while (fed < batches.size() && (fed < 20 || store_->find_session("", id)->steps_behind == 0)) {
      sessions_->ingest_batch("", id, batches[fed++]);
    }
    return fed;
  }

  std::filesystem::path dir_;
  std::atomic<std::int64_t> wall_ms_ = 1'700'000'000'000;  // Unix time
  std::atomic<std::int64_t> idle_ms_ = 1'000'000;          // since some boot
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<SessionService> sessions_;
};

// A session left idle leaves memory; its reads come from the store, and its next batch replays it
// so that it goes on bit for bit as a session fed without a pause.
TEST_F(SessionUnloadTest, IdleSessionLeavesMemoryAndContinuesBitForBit) {
  const std::vector<std::string> batches =
      one_second_batches(core::simulate_walk(core::corridor_scenario()));
  ASSERT_GT(batches.size(), 40u);
  const std::string paused = create();
  const std::string straight = create();
  for (const std::string& batch : batches) sessions_->ingest_batch("", straight, batch);
  for (std::size_t i = 0; i < batches.size() / 2; ++i) {
    sessions_->ingest_batch("", paused, batches[i]);
  }
  const std::vector<core::Step> before = sessions_->steps("", paused, 0, 100'000);
  EXPECT_EQ(sessions_->resident_sessions(), 2u);

  // Idle time is the idle clock's: the wall clock set a day ahead (an NTP step) unloads nothing,
  // and its times are the ones stored.
  wall_ms_ += 86'400'000;
  const std::string other = create();
  EXPECT_EQ(sessions_->get_session("", other).created_at_ms, wall_ms_.load());
  idle_ms_ += kIdleMs - 1000;
  sessions_->ingest_batch("", other, batches[0]);  // not idle long enough yet
  EXPECT_EQ(sessions_->resident_sessions(), 3u);
  // Nor does the wall clock set back keep them: idle for kIdleMs now, and a second since the
  // last look.
  wall_ms_ -= 2 * 86'400'000;
  idle_ms_ += 1000;
  sessions_->ingest_batch("", other, batches[1]);
  // Their latest steps, without a row until a few more came, are written first; the next look
  // unloads them.
  EXPECT_EQ(sessions_->resident_sessions(), 3u);
  idle_ms_ += 1000;
  sessions_->ingest_batch("", other, batches[2]);
  EXPECT_EQ(sessions_->resident_sessions(), 1u);  // only the one just used

  expect_same_steps(sessions_->steps("", paused, 0, 100'000), before);  // from the store
  EXPECT_EQ(sessions_->resident_sessions(), 1u);                        // reading does not load it
  for (std::size_t i = batches.size() / 2; i < batches.size(); ++i) {
    sessions_->ingest_batch("", paused, batches[i]);
  }
  const std::vector<core::Step> resumed = sessions_->steps("", paused, 0, 100'000);
  EXPECT_GT(resumed.size(), before.size() + 20);
  expect_same_steps(resumed, sessions_->steps("", straight, 0, 100'000));
  const core::PipelineSummary a = sessions_->get_session("", paused).result.engine;
  const core::PipelineSummary b = sessions_->get_session("", straight).result.engine;
  EXPECT_EQ(a.distance_m, b.distance_m);
  EXPECT_EQ(a.position_m, b.position_m);
  EXPECT_EQ(a.ins.position_m, b.ins.position_m);
}

// A server stopped without warning (here: a second service on the same file, the first never
// writing again) leaves a session's latest steps without rows. Its next read loads the session,
// whose replay writes them: the steps served and stored are the ones served before.
TEST_F(SessionUnloadTest, StepsWithoutARowWhenTheServerStopsAreWrittenByTheNextLoad) {
  const std::vector<std::string> batches =
      one_second_batches(core::simulate_walk(core::corridor_scenario()));
  const std::string id = create();
  const std::size_t fed = feed_until_steps_behind(id, batches);
  ASSERT_LT(fed, batches.size());
  const std::vector<core::Step> before = sessions_->steps("", id, 0, 100'000);  // from memory
  const auto behind = static_cast<std::size_t>(store_->find_session("", id)->steps_behind);
  ASSERT_GT(before.size(), behind);
  EXPECT_EQ(store_->load_steps(id, 0, 100'000).size(), before.size() - behind);

  SessionService service(*store_, {}, wall_clock(), idle_clock());
  expect_same_steps(service.steps("", id, 0, 100'000), before);
  EXPECT_EQ(store_->find_session("", id)->steps_behind, 0);
  expect_same_steps(store_->load_steps(id, 0, 100'000), before);
  // And the session goes on from there as one never interrupted.
  for (std::size_t i = fed; i < batches.size(); ++i) service.ingest_batch("", id, batches[i]);
  service.end_session("", id);
  const std::string straight = create();
  for (const std::string& batch : batches) sessions_->ingest_batch("", straight, batch);
  sessions_->end_session("", straight);
  expect_same_steps(store_->load_steps(id, 0, 100'000), store_->load_steps(straight, 0, 100'000));
}

// A server that stops cleanly writes them itself: nothing is left for a replay.
TEST_F(SessionUnloadTest, AStoppingServerWritesTheStepsWithoutARow) {
  const std::vector<std::string> batches =
      one_second_batches(core::simulate_walk(core::corridor_scenario()));
  const std::string id = create();
  const std::size_t fed = feed_until_steps_behind(id, batches);
  ASSERT_LT(fed, batches.size());
  const std::vector<core::Step> served = sessions_->steps("", id, 0, 100'000);
  sessions_->shutdown();
  EXPECT_EQ(store_->find_session("", id)->steps_behind, 0);
  expect_same_steps(store_->load_steps(id, 0, 100'000), served);
}

// A session some request holds (here a wait for its next step, as the event stream makes) stays
// in memory however long it is idle: were it unloaded, the next batch would load a second copy
// and the waiter, on the first, would never see its step.
TEST_F(SessionUnloadTest, SessionBeingWaitedOnStaysAndItsWaiterSeesTheNextStep) {
  const std::vector<std::string> batches =
      one_second_batches(core::simulate_walk(core::corridor_scenario()));
  const std::string watched = create();
  sessions_->ingest_batch("", watched, batches[0]);
  const std::uint64_t next_step = sessions_->steps("", watched, 0, 100'000).size();
  StepUpdate update;
  std::thread waiter([&] {
    update = sessions_->wait_for_steps("", watched, next_step, std::chrono::seconds(20));
  });
  // Each look, with the session idle ten times the limit, unloads it until the waiter holds it
  // (the copy the waiter loads itself, should it start late); two looks in a row keeping it (the
  // first may only write its steps without a row) show it is held.
  int kept_in_a_row = 0;
  for (int look = 0; look < 20'000 && kept_in_a_row < 2; ++look) {
    idle_ms_ += 10 * kIdleMs;
    kept_in_a_row = sessions_->resident_sessions() == 1 ? kept_in_a_row + 1 : 0;
    if (kept_in_a_row == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_EQ(kept_in_a_row, 2) << "the waiter never held the session";
  for (std::size_t i = 1; i < batches.size(); ++i) {
    if (sessions_->ingest_batch("", watched, batches[i]).steps > next_step) break;
  }
  waiter.join();
  ASSERT_FALSE(update.steps.empty());
  EXPECT_EQ(update.steps.front().index, next_step);
}

}  // namespace
}  // namespace pedonav::service
