// A session in memory keeps only its latest steps (ServiceLimits::resident_steps); pages and
// event streams of older ones come from the store. The service over real SQLite files: one
// service forgets after a few dozen steps, the other keeps every step, and both answer the same.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/pipeline.h"
#include "core/simulator.h"
#include "service/session_service.h"
#include "storage/store.h"
#include "tests/service/walk_batches.h"

namespace pedonav::service {
namespace {

constexpr std::size_t kResidentSteps = 16;

// A step's x as stored in a session's database file, read and written through a connection of the
// test's own: a page showing a value changed there was read from the store, not from memory.
class StoredStep {
 public:
  StoredStep(const std::filesystem::path& db, std::uint64_t index) : index_(index) {
    EXPECT_EQ(sqlite3_open(db.c_str(), &db_), SQLITE_OK) << db;
    sqlite3_busy_timeout(db_, 10'000);
  }
  ~StoredStep() { sqlite3_close(db_); }
  StoredStep(const StoredStep&) = delete;
  StoredStep& operator=(const StoredStep&) = delete;

  double x_m() const {
    sqlite3_stmt* statement = prepare("SELECT x_m FROM steps WHERE step_index = ?1");
    EXPECT_EQ(sqlite3_step(statement), SQLITE_ROW) << "step " << index_ << " is not stored";
    const double x_m = sqlite3_column_double(statement, 0);
    sqlite3_finalize(statement);
    return x_m;
  }
  void set_x_m(double x_m) {
    sqlite3_stmt* statement = prepare("UPDATE steps SET x_m = ?2 WHERE step_index = ?1");
    sqlite3_bind_double(statement, 2, x_m);
    EXPECT_EQ(sqlite3_step(statement), SQLITE_DONE) << sqlite3_errmsg(db_);
    EXPECT_EQ(sqlite3_changes(db_), 1);
    sqlite3_finalize(statement);
  }

 private:
  sqlite3_stmt* prepare(const char* sql) const {
    sqlite3_stmt* statement = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db_, sql, -1, &statement, nullptr), SQLITE_OK)
        << sqlite3_errmsg(db_);
    sqlite3_bind_int64(statement, 1, static_cast<sqlite3_int64>(index_));
    return statement;
  }

  sqlite3* db_ = nullptr;
  std::uint64_t index_;
};

class SessionStepWindowTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("pedonav_window_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    windowed_store_ = storage::open_sqlite_store((dir_ / "windowed.db").string());
    full_store_ = storage::open_sqlite_store((dir_ / "full.db").string());
    limits_.resident_steps = kResidentSteps;
    ServiceLimits full;
    full.resident_steps = 1'000'000;
    windowed_ = std::make_unique<SessionService>(*windowed_store_, limits_, clock_);
    full_ = std::make_unique<SessionService>(*full_store_, full, clock_);
    windowed_->create_session("", nlohmann::json::object(), "walk");
    full_->create_session("", nlohmann::json::object(), "walk");
  }
  void TearDown() override {
    windowed_.reset();
    full_.reset();
    windowed_store_.reset();
    full_store_.reset();
    std::filesystem::remove_all(dir_);
  }
  void ingest(const std::string& batch) {
    windowed_new_steps_ += windowed_->ingest_batch("", "walk", batch).new_steps;
    full_->ingest_batch("", "walk", batch);
  }

  std::filesystem::path dir_;
  ServiceLimits limits_;  // the windowed service's
  std::function<std::int64_t()> clock_ = [] { return std::int64_t{1'700'000'000'000}; };
  std::unique_ptr<storage::Store> windowed_store_;
  std::unique_ptr<storage::Store> full_store_;
  std::unique_ptr<SessionService> windowed_;
  std::unique_ptr<SessionService> full_;
  std::uint64_t windowed_new_steps_ = 0;  // as the acknowledgements counted them
};

// Every page, wherever it starts (before the kept steps, across their first one, among them), is
// the one a service keeping every step gives; so are the trajectory pages and an event stream
// joining at step 0 — while the walk goes on, after a gap is filled (the session recomputed),
// after a restart (the session replayed), a reprocessing and the session's end.
TEST_F(SessionStepWindowTest, PagesOfForgottenStepsComeFromTheStoreUnchanged) {
  const std::vector<std::string> batches =
      one_second_batches(core::simulate_walk(core::square_scenario()));
  ASSERT_GT(batches.size(), 30u);
  const std::string held_back = batches[10];
  const auto compare_everything = [&] {
    const std::uint64_t count = full_->get_session("", "walk").result.engine.steps;
    ASSERT_GT(count, 4 * kResidentSteps);
    for (std::uint64_t since = 0; since <= count; ++since) {
      for (const std::size_t limit : {std::size_t{1}, std::size_t{7}, std::size_t{100'000}}) {
        expect_same_steps(windowed_->steps("", "walk", since, limit),
                          full_->steps("", "walk", since, limit));
        EXPECT_EQ(windowed_->trajectory_json("", "walk", since, limit),
                  full_->trajectory_json("", "walk", since, limit))
            << "since " << since << " limit " << limit;
      }
    }
    for (const std::uint64_t since : {std::uint64_t{0}, count - kResidentSteps / 2}) {
      const StepUpdate windowed = windowed_->wait_for_steps("", "walk", since, {});
      const StepUpdate full = full_->wait_for_steps("", "walk", since, {});
      ASSERT_EQ(full.steps.size(), count - since);
      expect_same_steps(windowed.steps, full.steps);
    }
  };
  for (std::size_t seq = 0; seq < batches.size(); ++seq) {
    if (seq == 10) continue;
    ingest(batches[seq]);
    // A dashboard following the walk: its pages written from the kept steps as they are trimmed.
    const std::uint64_t count = full_->get_session("", "walk").result.engine.steps;
    const std::uint64_t since = count > 4 ? count - 4 : 0;
    EXPECT_EQ(windowed_->trajectory_json("", "walk", since, 100),
              full_->trajectory_json("", "walk", since, 100))
        << "after batch " << seq;
  }
  compare_everything();
  EXPECT_EQ(windowed_new_steps_, windowed_->get_session("", "walk").result.engine.steps);
  // The trimming observed: steps behind the kept ones, moved 100 m in both files, are read back
  // moved by the windowed service (from its store) and unmoved by the other (from memory).
  const std::uint64_t count = full_->get_session("", "walk").result.engine.steps;
  for (const std::uint64_t index : {std::uint64_t{0}, count - 2 * kResidentSteps}) {
    StoredStep windowed_file(dir_ / "windowed.db", index);
    StoredStep full_file(dir_ / "full.db", index);
    const double x_m = full_file.x_m();
    ASSERT_EQ(windowed_file.x_m(), x_m);
    windowed_file.set_x_m(x_m + 100.0);
    full_file.set_x_m(x_m + 100.0);
    EXPECT_EQ(windowed_->steps("", "walk", index, 1).at(0).position_m.x(), x_m + 100.0)
        << "step " << index << " of " << count << " is still in memory";
    EXPECT_EQ(full_->steps("", "walk", index, 1).at(0).position_m.x(), x_m);
    windowed_file.set_x_m(x_m);
    full_file.set_x_m(x_m);
  }
  ingest(held_back);  // fills the gap: both recompute the session from its batches
  compare_everything();

  windowed_ = std::make_unique<SessionService>(*windowed_store_, limits_, clock_);  // a restart
  compare_everything();
  const auto longer_steps = nlohmann::json::parse(R"({"settings": {"step_length_m": 0.9}})");
  windowed_->reprocess("", "walk", longer_steps);
  full_->reprocess("", "walk", longer_steps);
  compare_everything();
  windowed_->end_session("", "walk");
  full_->end_session("", "walk");
  compare_everything();
}

// The pipeline lets go of its oldest steps and goes on counting: indices, positions and the
// summary are those of a pipeline that forgot nothing, and the memory kept is bounded.
TEST(PipelineForgetStepsTest, KeepsTheLatestStepsAndCountsOn) {
  const core::SimulatedWalk walk = core::simulate_walk(core::square_scenario());
  std::vector<core::Sample> samples = walk.accelerometer;
  samples.insert(samples.end(), walk.gyroscope.begin(), walk.gyroscope.end());
  std::stable_sort(samples.begin(), samples.end(),
                   [](const core::Sample& a, const core::Sample& b) { return a.t_ns < b.t_ns; });
  core::Pipeline forgetting;
  core::Pipeline keeping;
  constexpr std::size_t kKeep = 8;
  constexpr std::size_t kHeadroom = 2;
  for (const core::Sample& sample : samples) {
    forgetting.add(sample);
    keeping.add(sample);
    if (forgetting.steps().size() > kKeep + kHeadroom) {
      EXPECT_TRUE(forgetting.forget_steps(kKeep, kKeep + kHeadroom));
      EXPECT_EQ(forgetting.steps().capacity(), kKeep + kHeadroom);
    }
    ASSERT_LE(forgetting.steps().size(), kKeep + kHeadroom);
  }
  ASSERT_GT(keeping.steps().size(), 4 * kKeep);
  EXPECT_EQ(forgetting.step_count(), keeping.steps().size());
  const std::vector<core::Step>& all = keeping.steps();
  const std::vector<core::Step> tail(
      all.end() - static_cast<std::ptrdiff_t>(forgetting.steps().size()), all.end());
  expect_same_steps(forgetting.steps(), tail);
  EXPECT_FALSE(forgetting.forget_steps(1000, 1000));  // fewer than that: all kept, in more room
  EXPECT_EQ(forgetting.steps().capacity(), 1000u);
  expect_same_steps(forgetting.steps(), tail);
  EXPECT_EQ(forgetting.summary().distance_m, keeping.summary().distance_m);
}

}  // namespace
}  // namespace pedonav::service
