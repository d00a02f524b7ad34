// The ingest rule: a batch is applied whole or refused whole, and nothing a later batch does may
// drop samples of an earlier acknowledged one. The service over a real SQLite file, fed the
// simulated corridor as a phone would post it: long batches in either array order, gap fills that
// fit or do not, clock jumps, retries with the same or another body, and uploads that fail midway.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/pipeline.h"
#include "core/simulator.h"
#include "core/stream_merger.h"
#include "service/service_error.h"
#include "service/session_service.h"
#include "storage/store.h"
#include "tests/service/walk_batches.h"
#include "tests/sqlite_exec.h"

namespace pedonav::service {
namespace {

using nlohmann::json;
constexpr std::int64_t kNsPerS = 1'000'000'000;

// The walk's samples in [from_s, to_s) as one batch, each sensor's array in time order, the
// gyroscope's first when asked; times shifted by shift_ns.
std::string batch_text(const core::SimulatedWalk& walk, std::int64_t seq, double from_s,
                       double to_s, bool gyroscope_first, std::int64_t shift_ns = 0) {
  json batch = {{"seq", seq}};
  const auto add = [&](const std::vector<core::Sample>& samples, const char* key) {
    batch[key] = json::array();
    for (const core::Sample& s : samples) {
      const double t_s = core::ns_to_s(s.t_ns);
      if (t_s >= from_s && t_s < to_s) {
        batch[key].push_back({s.t_ns + shift_ns, s.value.x(), s.value.y(), s.value.z()});
      }
    }
  };
  if (gyroscope_first) add(walk.gyroscope, "gyroscope");
  add(walk.accelerometer, "accelerometer");
  if (!gyroscope_first) add(walk.gyroscope, "gyroscope");
  return batch.dump();
}

// The kind of the refusal; its detail goes to *detail when given.
ServiceError::Kind refusal(const std::function<void()>& call, std::string* detail = nullptr) {
  try {
    call();
  } catch (const ServiceError& error) {
    if (detail != nullptr) *detail = error.what();
    return error.kind();
  }
  ADD_FAILURE() << "not refused";
  return ServiceError::Kind::kBadRequest;
}

class SessionIngestRulesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("pedonav_ingest_rules_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    open();
    walk_ = core::simulate_walk(core::corridor_scenario());
    duration_s_ = core::ns_to_s(walk_.accelerometer.back().t_ns) + 1.0;
  }
  void TearDown() override {
    sessions_.reset();
    store_.reset();
    std::filesystem::remove_all(dir_);
  }
  // (Re)opens the store and the service, as a restarted server does.
  void open() {
    sessions_.reset();
    store_.reset();
    store_ = storage::open_sqlite_store((dir_ / "test.db").string());
    sessions_ = std::make_unique<SessionService>(*store_, ServiceLimits{}, [] { return 0; });
  }
  std::string create() {
    return sessions_->create_session("", json::object(), std::nullopt).session.id;
  }
  IngestAck post(const std::string& id, const std::string& body) {
    return sessions_->ingest_batch("", id, body);
  }
  std::vector<core::Step> steps(const std::string& id) {
    return sessions_->steps("", id, 0, 100'000);
  }
  // The walk in batches of batch_s seconds.
  std::string post_walk(double batch_s, bool gyroscope_first) {
    const std::string id = create();
    std::int64_t seq = 0;
    for (double from = 0.0; from < duration_s_; from += batch_s) {
      post(id, batch_text(walk_, seq++, from, from + batch_s, gyroscope_first));
    }
    return id;
  }
  void sql(const std::string& statement) { testing::exec_sql(dir_ / "test.db", statement); }

  std::filesystem::path dir_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<SessionService> sessions_;
  core::SimulatedWalk walk_;
  double duration_s_ = 0.0;
};

TEST_F(SessionIngestRulesTest, BatchLengthAndArrayOrderDoNotChangeTheResult) {
  const std::string reference = post_walk(1.0, false);
  const std::vector<core::Step> expected = steps(reference);
  ASSERT_GT(expected.size(), 80u);
  // The engine fed every sample at once in time order: what the 1 s batches must give too.
  core::Pipeline pipeline;
  std::vector<core::Sample> all = walk_.accelerometer;
  all.insert(all.end(), walk_.gyroscope.begin(), walk_.gyroscope.end());
  pipeline.add(core::time_ordered(all));
  expect_same_steps(pipeline.steps(), expected);

  for (const double batch_s : {1.0, 2.0, 5.5, 7.0, 10.0, 13.0, 30.0, 60.0, 120.0}) {
    for (const bool gyroscope_first : {false, true}) {
      SCOPED_TRACE(::testing::Message()
                   << batch_s << " s batches, gyroscope first " << gyroscope_first);
      const std::string id = post_walk(batch_s, gyroscope_first);
      expect_same_steps(steps(id), expected);
      EXPECT_EQ(sessions_->get_session("", id).result.engine.late_samples, 0u);
    }
  }
}

TEST_F(SessionIngestRulesTest, GapFillThatDoesNotFitIsRefusedAndChangesNothing) {
  const std::string id = create();
  for (std::int64_t seq = 0; seq <= 20; ++seq) {
    if (seq != 10) post(id, batch_text(walk_, seq, double(seq), double(seq + 1), false));
  }
  const std::vector<core::Step> before = steps(id);
  // Seq 10 with times 15 s later: it would overlap seq 11-20.
  std::string detail;
  EXPECT_EQ(
      refusal([&] { post(id, batch_text(walk_, 10, 10.0, 11.0, false, 15 * kNsPerS)); }, &detail),
      ServiceError::Kind::kUnprocessable);
  EXPECT_NE(detail.find("seq 10 fills a gap, but its accelerometer samples end at"),
            std::string::npos)
      << detail;
  // And 0.5 s earlier: it would overlap seq 9.
  EXPECT_EQ(
      refusal([&] { post(id, batch_text(walk_, 10, 10.0, 11.0, false, -kNsPerS / 2)); }, &detail),
      ServiceError::Kind::kUnprocessable);
  EXPECT_NE(detail.find("seq 10 fills a gap, but its accelerometer samples start at"),
            std::string::npos)
      << detail;
  expect_same_steps(steps(id), before);
  EXPECT_EQ(store_->batch_seqs(id).size(), 20u);
  // The session is not wedged: the next batch and the right fill are taken.
  post(id, batch_text(walk_, 21, 21.0, 22.0, false));
  const IngestAck fill = post(id, batch_text(walk_, 10, 10.0, 11.0, false));
  EXPECT_FALSE(fill.duplicate);
  EXPECT_EQ(fill.late_samples, 0u);
  for (std::int64_t seq = 22; double(seq) < duration_s_; ++seq) {
    post(id, batch_text(walk_, seq, double(seq), double(seq + 1), false));
  }
  expect_same_steps(steps(id), steps(post_walk(1.0, false)));
}

// Retries of lost batches, each posted 5 batches late: the fills replay from the nearest
// checkpoint before them, and give the steps, the track and the summary of the walk in order.
TEST_F(SessionIngestRulesTest, LateRetriesGiveWhatTheWalkInOrderGives) {
  std::vector<std::int64_t> order;
  for (std::int64_t seq = 0; double(seq) < duration_s_; ++seq) order.push_back(seq);
  for (std::size_t i = 3; i + 5 < order.size(); i += 10)
    std::rotate(&order[i], &order[i + 1], &order[i + 6]);
  const std::string id = create();
  for (const std::int64_t seq : order) {
    post(id, batch_text(walk_, seq, double(seq), double(seq + 1), false));
  }
  EXPECT_GE(sessions_->fill_replays().from_checkpoint, 2u);
  EXPECT_GE(sessions_->fill_replays().from_start, 1u);
  const std::string reference = post_walk(1.0, false);
  expect_same_steps(steps(id), steps(reference));
  const std::vector<core::TrackPoint> track = sessions_->track("", id, INT64_MIN, 1'000'000);
  const std::vector<core::TrackPoint> expected =
      sessions_->track("", reference, INT64_MIN, 1'000'000);
  ASSERT_EQ(track.size(), expected.size());
  for (std::size_t i = 0; i < track.size(); ++i) {
    EXPECT_EQ(track[i].t_ns, expected[i].t_ns) << i;
    EXPECT_EQ(track[i].position_m, expected[i].position_m) << i;
    EXPECT_EQ(track[i].ins_position_m, expected[i].ins_position_m) << i;
  }
  EXPECT_EQ(store_->find_session("", id)->summary_json,
            store_->find_session("", reference)->summary_json);
  open();  // and the replay from the store agrees
  expect_same_steps(steps(id), steps(reference));
}

TEST_F(SessionIngestRulesTest, WaiterIsToldOfTheStepsAFillOrAReprocessChanged) {
  const std::string id = create();
  for (std::int64_t seq = 0; seq <= 30; ++seq) {
    if (seq != 10) post(id, batch_text(walk_, seq, double(seq), double(seq + 1), false));
  }
  // A stream that has sent every step so far.
  const StepUpdate first = sessions_->wait_for_steps("", id, 0, std::chrono::milliseconds(0));
  ASSERT_FALSE(first.steps.empty());
  EXPECT_FALSE(first.reset_from_index);
  const std::uint64_t sent = first.steps.back().index + 1;
  const std::vector<core::Step> before = steps(id);
  post(id, batch_text(walk_, 10, 10.0, 11.0, false));  // the gap filled: steps after it move
  const std::vector<core::Step> after = steps(id);
  std::uint64_t changed = 0;
  while (changed < before.size() && changed < after.size() &&
         before[changed].position_m == after[changed].position_m &&
         before[changed].t_ns == after[changed].t_ns) {
    ++changed;
  }
  ASSERT_LT(changed, sent);  // the fill changed steps the stream has

  const StepUpdate reset =
      sessions_->wait_for_steps("", id, sent, std::chrono::milliseconds(0), first.generation);
  ASSERT_TRUE(reset.reset_from_index);
  EXPECT_LE(*reset.reset_from_index, changed);
  EXPECT_TRUE(reset.steps.empty());
  // From there on, the recomputed steps, and no second reset for the same generation.
  const StepUpdate again = sessions_->wait_for_steps(
      "", id, *reset.reset_from_index, std::chrono::milliseconds(0), reset.generation);
  EXPECT_FALSE(again.reset_from_index);
  ASSERT_FALSE(again.steps.empty());
  EXPECT_EQ(again.steps.front().index, *reset.reset_from_index);
  EXPECT_EQ(again.steps.front().position_m, after[*reset.reset_from_index].position_m);

  // A reprocess changes every step: the waiter starts again from 0.
  sessions_->reprocess("", id, {{"settings", {{"step_length_m", 0.6}}}});
  const StepUpdate reprocessed =
      sessions_->wait_for_steps("", id, sent, std::chrono::milliseconds(0), again.generation);
  ASSERT_TRUE(reprocessed.reset_from_index);
  EXPECT_EQ(*reprocessed.reset_from_index, 0u);
}

TEST_F(SessionIngestRulesTest, ClockJumpIsRefusedAndTheSessionContinues) {
  const std::string id = create();
  post(id, batch_text(walk_, 0, 0.0, 1.0, false));
  // One batch an hour ahead: refused before it is stored.
  EXPECT_EQ(refusal([&] { post(id, batch_text(walk_, 1, 1.0, 2.0, false, 3600 * kNsPerS)); }),
            ServiceError::Kind::kUnprocessable);
  EXPECT_EQ(store_->batch_seqs(id).size(), 1u);
  // A batch whose own samples jump is refused as well.
  json jumping = json::parse(batch_text(walk_, 1, 1.0, 2.0, false));
  jumping["accelerometer"].back()[0] =
      jumping["accelerometer"].back()[0].get<std::int64_t>() + 3600 * kNsPerS;
  EXPECT_EQ(refusal([&] { post(id, jumping.dump()); }), ServiceError::Kind::kUnprocessable);
  // The same seq with the right times, and every later batch, are taken.
  for (std::int64_t seq = 1; double(seq) < duration_s_; ++seq) {
    post(id, batch_text(walk_, seq, double(seq), double(seq + 1), false));
  }
  expect_same_steps(steps(id), steps(post_walk(1.0, false)));
}

TEST_F(SessionIngestRulesTest, RetryIsComparedWithTheStoredBatch) {
  const std::string id = create();
  post(id, batch_text(walk_, 0, 0.0, 1.0, false));
  post(id, batch_text(walk_, 1, 1.0, 2.0, false));
  // The same samples, the arrays in the other order: the same batch.
  EXPECT_TRUE(post(id, batch_text(walk_, 1, 1.0, 2.0, true)).duplicate);
  open();  // also once the session is replayed from the store
  EXPECT_TRUE(post(id, batch_text(walk_, 1, 1.0, 2.0, false)).duplicate);
  // Other samples under a stored seq: 409, and the stored batch stays.
  EXPECT_EQ(refusal([&] { post(id, batch_text(walk_, 1, 2.0, 3.0, false)); }),
            ServiceError::Kind::kConflict);
  EXPECT_EQ(store_->load_batch(id, 1)->sample_count,
            store_->load_batch(post_walk(1.0, false), 1)->sample_count);
}

TEST_F(SessionIngestRulesTest, UploadThatFailsMidwayStoresNothingAndItsRetrySucceeds) {
  std::vector<core::Sample> samples = walk_.accelerometer;
  samples.insert(samples.end(), walk_.gyroscope.begin(), walk_.gyroscope.end());
  const std::string reference = create();
  sessions_->upload_recording("", reference, samples);

  const std::string id = create();
  // The fourth of the upload's batches fails to insert.
  sql("CREATE TRIGGER refuse BEFORE INSERT ON batches WHEN NEW.seq = 3 "
      "BEGIN SELECT RAISE(ABORT, 'injected failure'); END");
  EXPECT_THROW(sessions_->upload_recording("", id, samples), storage::StoreError);
  EXPECT_TRUE(store_->batch_seqs(id).empty());
  EXPECT_EQ(sessions_->get_session("", id).batches, 0);
  sql("DROP TRIGGER refuse");
  const SessionInfo uploaded = sessions_->upload_recording("", id, samples);
  EXPECT_EQ(uploaded.batches, store_->find_session("", reference)->batch_count);
  expect_same_steps(steps(id), steps(reference));
  open();
  expect_same_steps(steps(id), steps(reference));
}

}  // namespace
}  // namespace pedonav::service
