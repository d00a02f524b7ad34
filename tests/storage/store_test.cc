// The Store's behaviour, run on each backend: SQLite, and PostgreSQL when PEDONAV_TEST_POSTGRES
// names a server (tests/storage/test_database.h). What only one backend has (SQLite's file
// migrations, WAL and checkpoints) is tested in sqlite_store_test.cc and postgres_store_test.cc.
#include "storage/store.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "storage/open_store.h"
#include "storage/postgres_schema.h"
#include "storage/sqlite_schema.h"
#include "storage/track_chunk.h"
#include "tests/storage/store_test_data.h"
#include "tests/storage/test_database.h"

namespace pedonav::storage {
namespace {

using namespace std::string_literals;
using namespace test;

// Each test gets a fresh, empty database of its backend.
class StoreTest : public ::testing::TestWithParam<Backend> {
 protected:
  void SetUp() override {
    if (GetParam() == Backend::kPostgres && !postgres_test_server()) GTEST_SKIP() << kNoPostgres;
    database_ = std::make_unique<TestDatabase>(
        GetParam(), ::testing::UnitTest::GetInstance()->current_test_info()->name());
    store_ = database_->open();
  }
  void TearDown() override {
    store_.reset();
    database_.reset();
  }

  void reopen() {
    store_.reset();
    store_ = database_->open();
  }

  // The first column of the first row of `sql`, read with a connection of the test's own.
  std::string query_text(const std::string& sql_text) const {
    return database_->query_text(sql_text);
  }
  // The SQL (or value) for the backend under test.
  const char* sql(const char* sqlite, const char* postgres) const {
    return GetParam() == Backend::kSqlite ? sqlite : postgres;
  }
  std::string schema_version() const {
    return query_text(sql("PRAGMA user_version", "SELECT version FROM schema_version"));
  }
  std::string latest_schema_version() const {
    return std::to_string(GetParam() == Backend::kSqlite ? sqlite_migrations().size()
                                                         : postgres_migrations().size());
  }

  std::unique_ptr<TestDatabase> database_;
  std::unique_ptr<Store> store_;
};

std::vector<std::string> ids_of(const std::vector<SessionRecord>& sessions) {
  std::vector<std::string> ids;
  for (const SessionRecord& session : sessions) ids.push_back(session.id);
  return ids;
}

TEST_P(StoreTest, FindReturnsTheCreatedSessionWithEveryField) {
  SessionRecord created = session_record("s1", "alice", 1234);
  created.summary_json = R"({"steps":0})";
  ASSERT_TRUE(store_->create_session(created));

  const std::optional<SessionRecord> found = store_->find_session("alice", "s1");
  ASSERT_TRUE(found.has_value());
  EXPECT_EQ(found->id, "s1");
  EXPECT_EQ(found->owner, "alice");
  EXPECT_EQ(found->device_id, "pixel-7");
  EXPECT_EQ(found->name, "walk s1");
  EXPECT_EQ(found->created_at_ms, 1234);
  EXPECT_EQ(found->settings_json, R"({"mode":"default"})");
  EXPECT_EQ(found->summary_json, R"({"steps":0})");
  EXPECT_EQ(found->batch_count, 0);
  EXPECT_EQ(found->sample_count, 0);
  EXPECT_EQ(found->max_seq, -1);
}

// JSON can carry any code point into a name or a label, NUL included ("\u0000").
TEST_P(StoreTest, NamesAndLabelsKeepEveryByteIncludingNul) {
  SessionRecord session = session_record("s1");
  session.name = "walk\0two\n\x7f end"s;
  ASSERT_TRUE(store_->create_session(session));
  EXPECT_EQ(store_->find_session("alice", "s1")->name, session.name);
  const PushTokenRecord token{.id = "pt_1",
                              .owner = "alice",
                              .app = "sensorlogger",
                              .label = "phone\0 one"s,
                              .token_sha256 = std::string(64, 'a'),
                              .created_at_ms = 5,
                              .revoked_at_ms = std::nullopt};
  ASSERT_TRUE(store_->create_push_token(token));
  EXPECT_EQ(store_->list_push_tokens("alice").at(0).label, token.label);
}

TEST_P(StoreTest, CreateRejectsAnExistingIdEvenForAnotherOwner) {
  ASSERT_TRUE(store_->create_session(session_record("s1", "alice")));
  SessionRecord again = session_record("s1", "bob");
  again.name = "other";
  EXPECT_FALSE(store_->create_session(again));
  EXPECT_FALSE(store_->find_session("bob", "s1").has_value());
  EXPECT_EQ(store_->find_session("alice", "s1")->name, "walk s1");
}

TEST_P(StoreTest, EmptyOwnerIsAnOwnerLikeAnyOther) {
  ASSERT_TRUE(store_->create_session(session_record("s1", "")));
  EXPECT_TRUE(store_->find_session("", "s1").has_value());
  EXPECT_FALSE(store_->find_session("alice", "s1").has_value());
  EXPECT_EQ(store_->count_sessions(""), 1);
}

TEST_P(StoreTest, AnotherOwnerSeesNothing) {
  ASSERT_TRUE(store_->create_session(session_record("s1", "alice")));
  ASSERT_TRUE(store_->create_session(session_record("s2", "alice")));
  ASSERT_TRUE(store_->create_session(session_record("s3", "bob")));

  EXPECT_FALSE(store_->find_session("bob", "s1").has_value());
  EXPECT_EQ(ids_of(store_->list_sessions("bob", 10, std::nullopt)),
            (std::vector<std::string>{"s3"}));
  EXPECT_EQ(store_->count_sessions("alice"), 2);
  EXPECT_EQ(store_->count_sessions("bob"), 1);
  EXPECT_EQ(store_->count_sessions("carol"), 0);
  EXPECT_TRUE(store_->list_sessions("carol", 10, std::nullopt).empty());
  EXPECT_FALSE(store_->delete_session("bob", "s1"));
  EXPECT_TRUE(store_->find_session("alice", "s1").has_value());
  // A page cursor naming another owner's session continues nothing.
  EXPECT_TRUE(store_->list_sessions("bob", 10, "s1"s).empty());
}

TEST_P(StoreTest, ListIsNewestFirstWithIdBreakingTies) {
  ASSERT_TRUE(store_->create_session(session_record("a", "alice", 2000)));
  ASSERT_TRUE(store_->create_session(session_record("c", "alice", 1000)));
  ASSERT_TRUE(store_->create_session(session_record("b", "alice", 2000)));
  ASSERT_TRUE(store_->create_session(session_record("d", "alice", 3000)));

  EXPECT_EQ(ids_of(store_->list_sessions("alice", 10, std::nullopt)),
            (std::vector<std::string>{"d", "b", "a", "c"}));
  EXPECT_EQ(ids_of(store_->list_sessions("alice", 2, std::nullopt)),
            (std::vector<std::string>{"d", "b"}));
  EXPECT_TRUE(store_->list_sessions("alice", 0, std::nullopt).empty());
}

TEST_P(StoreTest, BeforeIdContinuesTheListPageByPage) {
  for (int i = 0; i < 7; ++i) {
    // Two sessions per millisecond, so pages split inside a tie.
    ASSERT_TRUE(store_->create_session(session_record("s" + std::to_string(i), "alice", i / 2)));
  }
  std::vector<std::string> seen;
  std::optional<std::string> before;
  for (int page = 0; page < 10; ++page) {
    const std::vector<SessionRecord> sessions = store_->list_sessions("alice", 3, before);
    if (sessions.empty()) break;
    EXPECT_LE(sessions.size(), 3u);
    for (const SessionRecord& session : sessions) seen.push_back(session.id);
    before = sessions.back().id;
  }
  EXPECT_EQ(seen, (std::vector<std::string>{"s6", "s5", "s4", "s3", "s2", "s1", "s0"}));
}

TEST_P(StoreTest, UnknownBeforeIdGivesAnEmptyPage) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  EXPECT_TRUE(store_->list_sessions("alice", 10, "nope"s).empty());
}

TEST_P(StoreTest, DeleteRemovesTheSessionWithItsBatchesStepsAndTrack) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  ASSERT_TRUE(store_->create_session(session_record("s2")));
  for (const char* id : {"s1", "s2"}) {
    BatchWrite write = batch_write(id, 0);
    write.new_steps = {make_step(0), make_step(1)};
    write.new_track_points = {make_point(10), make_point(20)};
    ASSERT_TRUE(store_->append_batch(write));
  }

  EXPECT_TRUE(store_->delete_session("alice", "s1"));
  EXPECT_FALSE(store_->find_session("alice", "s1").has_value());
  EXPECT_EQ(store_->count_sessions("alice"), 1);
  EXPECT_TRUE(store_->batch_seqs("s1").empty());
  EXPECT_TRUE(store_->load_steps("s1", 0, 100).empty());
  EXPECT_TRUE(store_->load_track("s1", 0, 100).empty());
  // The rows are gone from the file, not only unreachable; s2's remain.
  EXPECT_EQ(query_text("SELECT count(*) FROM batches"), "1");
  EXPECT_EQ(query_text("SELECT count(*) FROM steps"), "2");
  EXPECT_EQ(query_text("SELECT count(*) FROM track_chunks"), "1");
  EXPECT_EQ(store_->load_steps("s2", 0, 100).size(), 2u);
  EXPECT_FALSE(store_->delete_session("alice", "s1"));
}

TEST_P(StoreTest, AppendUpdatesTheSessionSummaryAndCounters) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  BatchWrite first = batch_write("s1", 4);
  first.batch.sample_count = 150;
  ASSERT_TRUE(store_->append_batch(first));
  BatchWrite second = batch_write("s1", 2);  // late, lower seq
  second.batch.sample_count = 50;
  second.summary_json = R"({"latest":true})";
  ASSERT_TRUE(store_->append_batch(second));

  const SessionRecord session = *store_->find_session("alice", "s1");
  EXPECT_EQ(session.batch_count, 2);
  EXPECT_EQ(session.sample_count, 200);
  EXPECT_EQ(session.max_seq, 4);
  EXPECT_EQ(session.summary_json, R"({"latest":true})");
}

TEST_P(StoreTest, DuplicateSeqIsRejectedAndWritesNothing) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  BatchWrite first = batch_write("s1", 1);
  first.new_steps = {make_step(0)};
  first.new_track_points = {make_point(100)};
  ASSERT_TRUE(store_->append_batch(first));

  BatchWrite again = batch_write("s1", 1);
  again.batch.payload = "different";
  again.batch.sample_count = 999;
  again.new_steps = {make_step(0), make_step(1)};
  again.new_steps[0].length_m = 9.0;
  again.new_track_points = {make_point(200)};
  again.summary_json = R"({"overwritten":true})";
  EXPECT_FALSE(store_->append_batch(again));

  const std::vector<BatchRecord> batches = store_->load_batches("s1");
  ASSERT_EQ(batches.size(), 1u);
  EXPECT_EQ(batches[0].payload, payload_for(1));
  EXPECT_EQ(batches[0].sample_count, 200);
  const std::vector<core::Step> steps = store_->load_steps("s1", 0, 100);
  ASSERT_EQ(steps.size(), 1u);
  EXPECT_EQ(steps[0].length_m, 0.75);
  ASSERT_EQ(store_->load_track("s1", 0, 100).size(), 1u);
  const SessionRecord session = *store_->find_session("alice", "s1");
  EXPECT_EQ(session.batch_count, 1);
  EXPECT_EQ(session.sample_count, 200);
  EXPECT_EQ(session.summary_json, first.summary_json);
}

TEST_P(StoreTest, AppendToAMissingSessionIsAStoreErrorAndWritesNothing) {
  const std::string message = store_error([&] { store_->append_batch(batch_write("ghost", 0)); });
  EXPECT_NE(message.find("append_batch"), std::string::npos) << message;
  EXPECT_NE(message.find("ghost"), std::string::npos) << message;
  EXPECT_EQ(query_text("SELECT count(*) FROM batches"), "0");
  // The store still works after the failure.
  ASSERT_TRUE(store_->create_session(session_record("ghost")));
  EXPECT_TRUE(store_->append_batch(batch_write("ghost", 0)));
}

TEST_P(StoreTest, AFailedAppendRollsBackEveryRowAndNamesTheCause) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  // Make the database refuse the track chunk, after the batch and its steps are inserted.
  database_->refuse_track_chunk_at(666);
  reopen();
  BatchWrite write = batch_write("s1", 0);
  write.new_steps = {make_step(0), make_step(1)};
  write.new_track_points = {make_point(666), make_point(700)};

  EXPECT_EQ(store_error([&] { store_->append_batch(write); }), "append_batch: injected failure");
  EXPECT_FALSE(store_->has_batch("s1", 0));
  EXPECT_TRUE(store_->load_steps("s1", 0, 100).empty());
  EXPECT_TRUE(store_->load_track("s1", 0, 100).empty());
  const SessionRecord session = *store_->find_session("alice", "s1");
  EXPECT_EQ(session.batch_count, 0);
  EXPECT_EQ(session.max_seq, -1);
  write.new_track_points.erase(write.new_track_points.begin());
  EXPECT_TRUE(store_->append_batch(write));
}

TEST_P(StoreTest, HasBatchIsScopedToTheSession) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  ASSERT_TRUE(store_->create_session(session_record("s2")));
  ASSERT_TRUE(store_->append_batch(batch_write("s1", 3)));
  EXPECT_TRUE(store_->has_batch("s1", 3));
  EXPECT_FALSE(store_->has_batch("s1", 4));
  EXPECT_FALSE(store_->has_batch("s2", 3));
  EXPECT_FALSE(store_->has_batch("ghost", 3));
}

TEST_P(StoreTest, BatchesComeBackInSeqOrderWhenAppendedOutOfOrder) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  for (std::int64_t seq : {5, 0, 3, 10, 1})
    ASSERT_TRUE(store_->append_batch(batch_write("s1", seq)));

  EXPECT_EQ(store_->batch_seqs("s1"), (std::vector<std::int64_t>{0, 1, 3, 5, 10}));
  const std::vector<BatchRecord> batches = store_->load_batches("s1");
  ASSERT_EQ(batches.size(), 5u);
  std::vector<std::int64_t> seqs;
  for (const BatchRecord& batch : batches) {
    seqs.push_back(batch.seq);
    EXPECT_EQ(batch.payload, payload_for(batch.seq));
    EXPECT_EQ(batch.received_at_ms, 5000 + batch.seq);
    EXPECT_EQ(batch.sample_count, 200);
  }
  EXPECT_EQ(seqs, (std::vector<std::int64_t>{0, 1, 3, 5, 10}));
  EXPECT_TRUE(store_->batch_seqs("ghost").empty());
}

TEST_P(StoreTest, PayloadRoundTripsByteForByteIncludingNulBytes) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  std::string every_byte;
  for (int i = 0; i < 256; ++i) every_byte.push_back(static_cast<char>(i));
  BatchWrite write = batch_write("s1", 0);
  write.batch.payload = "\0\0head\0"s + every_byte + every_byte + "\0"s;
  ASSERT_TRUE(store_->append_batch(write));
  BatchWrite empty = batch_write("s1", 1);
  empty.batch.payload.clear();
  ASSERT_TRUE(store_->append_batch(empty));

  const std::vector<BatchRecord> batches = store_->load_batches("s1");
  ASSERT_EQ(batches.size(), 2u);
  EXPECT_EQ(batches[0].payload.size(), 7u + 512u + 1u);
  EXPECT_EQ(batches[0].payload, write.batch.payload);
  EXPECT_EQ(batches[1].payload, "");
  EXPECT_EQ(query_text(sql("SELECT typeof(payload) FROM batches WHERE seq = 1",
                           "SELECT pg_typeof(payload) FROM batches WHERE seq = 1")),
            sql("blob", "bytea"));
}

TEST_P(StoreTest, StepsAndTrackPointsRoundTripEveryField) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  BatchWrite write = batch_write("s1", 0);
  core::Step step = make_step(7);
  step.heading_rad = -3.1415926535897931;
  write.new_steps = {step};
  core::TrackPoint point = make_point(123'456'789'012);
  point.ins_velocity_mps.z() = std::nan("");  // SQLite stores NaN as NULL
  point.ins_position_m.x() = 1.0e300;
  write.new_track_points = {point};
  ASSERT_TRUE(store_->append_batch(write));

  const std::vector<core::Step> steps = store_->load_steps("s1", 0, 10);
  ASSERT_EQ(steps.size(), 1u);
  EXPECT_EQ(steps[0].index, 7u);
  EXPECT_EQ(steps[0].t_ns, step.t_ns);
  EXPECT_EQ(steps[0].length_m, step.length_m);
  EXPECT_EQ(steps[0].heading_rad, step.heading_rad);
  EXPECT_EQ(steps[0].position_m, step.position_m);
  const std::vector<core::TrackPoint> track = store_->load_track("s1", 0, 10);
  ASSERT_EQ(track.size(), 1u);
  EXPECT_EQ(track[0].t_ns, point.t_ns);
  EXPECT_EQ(track[0].heading_rad, point.heading_rad);
  EXPECT_EQ(track[0].position_m, point.position_m);
  EXPECT_EQ(track[0].ins_position_m, point.ins_position_m);
  EXPECT_EQ(track[0].ins_velocity_mps.head<2>(), point.ins_velocity_mps.head<2>());
  EXPECT_TRUE(std::isnan(track[0].ins_velocity_mps.z()));
  EXPECT_EQ(track[0].accel_magnitude_mps2, point.accel_magnitude_mps2);
}

TEST_P(StoreTest, LoadStepsStartsAtSinceIndexAndStopsAtLimit) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  for (std::int64_t seq = 0; seq < 4; ++seq) {
    BatchWrite write = batch_write("s1", seq);
    for (std::uint64_t i = 0; i < 3; ++i) {
      write.new_steps.push_back(make_step(static_cast<std::uint64_t>(seq) * 3 + i));
    }
    ASSERT_TRUE(store_->append_batch(write));
  }
  auto indices = [](const std::vector<core::Step>& steps) {
    std::vector<std::uint64_t> result;
    for (const core::Step& step : steps) result.push_back(step.index);
    return result;
  };
  EXPECT_EQ(store_->load_steps("s1", 0, 1000).size(), 12u);
  EXPECT_EQ(indices(store_->load_steps("s1", 5, 3)), (std::vector<std::uint64_t>{5, 6, 7}));
  EXPECT_EQ(indices(store_->load_steps("s1", 10, 100)), (std::vector<std::uint64_t>{10, 11}));
  EXPECT_TRUE(store_->load_steps("s1", 12, 100).empty());
  EXPECT_TRUE(store_->load_steps("s1", 0, 0).empty());
  EXPECT_TRUE(store_->load_steps("s1", UINT64_MAX, 100).empty());
  EXPECT_EQ(store_->load_steps("s1", 0, SIZE_MAX).size(), 12u);
}

TEST_P(StoreTest, LoadTrackReturnsPointsStrictlyAfterSinceTime) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  ASSERT_TRUE(store_->create_session(session_record("s2")));
  BatchWrite write = batch_write("s1", 0);
  for (std::int64_t t : {300, 100, 200, 400, 500}) write.new_track_points.push_back(make_point(t));
  ASSERT_TRUE(store_->append_batch(write));
  BatchWrite other = batch_write("s2", 0);
  other.new_track_points = {make_point(250)};
  ASSERT_TRUE(store_->append_batch(other));

  auto times = [](const std::vector<core::TrackPoint>& track) {
    std::vector<std::int64_t> result;
    for (const core::TrackPoint& point : track) result.push_back(point.t_ns);
    return result;
  };
  EXPECT_EQ(times(store_->load_track("s1", 0, 100)),
            (std::vector<std::int64_t>{100, 200, 300, 400, 500}));
  EXPECT_EQ(times(store_->load_track("s1", 200, 2)), (std::vector<std::int64_t>{300, 400}));
  EXPECT_TRUE(store_->load_track("s1", 500, 100).empty());
  EXPECT_EQ(times(store_->load_track("s1", INT64_MIN, 1)), (std::vector<std::int64_t>{100}));
}

TEST_P(StoreTest, LoadTrackPagesAcrossTheChunksOfManyBatches) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  for (std::int64_t seq = 0; seq < 5; ++seq) {
    BatchWrite write = batch_write("s1", seq);
    for (std::int64_t i = 0; i < 10; ++i)
      write.new_track_points.push_back(make_point(seq * 10 + i));
    ASSERT_TRUE(store_->append_batch(write));
  }
  EXPECT_EQ(query_text("SELECT count(*) FROM track_chunks"), "5");  // a row per batch

  // Page by page, 7 at a time from the last time seen: every point once, in order.
  std::vector<std::int64_t> seen;
  std::int64_t since_t_ns = -1;
  for (int page = 0; page < 10; ++page) {
    const std::vector<core::TrackPoint> track = store_->load_track("s1", since_t_ns, 7);
    if (track.empty()) break;
    EXPECT_LE(track.size(), 7u);
    for (const core::TrackPoint& point : track) seen.push_back(point.t_ns);
    since_t_ns = track.back().t_ns;
  }
  std::vector<std::int64_t> all(50);
  for (std::int64_t t = 0; t < 50; ++t) all[static_cast<std::size_t>(t)] = t;
  EXPECT_EQ(seen, all);
  const std::vector<core::TrackPoint> from_middle = store_->load_track("s1", 24, 3);
  ASSERT_EQ(from_middle.size(), 3u);
  EXPECT_EQ(from_middle.front().t_ns, 25);
  EXPECT_EQ(from_middle.back().t_ns, 27);
  EXPECT_TRUE(store_->load_track("s1", 49, 10).empty());
  EXPECT_TRUE(store_->load_track("missing", -1, 10).empty());
}

TEST_P(StoreTest, AWholeSessionsTrackIsStoredInChunksOfAtMost64Points) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  std::vector<core::TrackPoint> track;
  for (std::int64_t t = 0; t < 150; ++t) track.push_back(make_point(1000 + t));
  store_->replace_results("s1", "{}", {}, track, "{}");
  EXPECT_EQ(query_text("SELECT count(*) FROM track_chunks"), "3");  // 64 + 64 + 22
  EXPECT_EQ(query_text("SELECT max(length(points)) FROM track_chunks"),
            std::to_string(64 * kTrackPointBytes));
  const std::vector<core::TrackPoint> across = store_->load_track("s1", 1060, 10);
  ASSERT_EQ(across.size(), 10u);  // from the first chunk into the second
  EXPECT_EQ(across.front().t_ns, 1061);
  EXPECT_EQ(across.back().t_ns, 1070);
  EXPECT_EQ(store_->load_track("s1", -1, SIZE_MAX).size(), 150u);
  EXPECT_EQ(store_->load_track("s1", 1148, 10).size(), 1u);
}

TEST_P(StoreTest, AChunkStartingWhereOneDoesIsRefusedAndReplacesNothing) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  BatchWrite write = batch_write("s1", 0);
  write.new_track_points = {make_point(100), make_point(200)};
  ASSERT_TRUE(store_->append_batch(write));
  core::TrackPoint again = make_point(100);
  again.accel_magnitude_mps2 = -1.0;
  EXPECT_NE(store_error([&] { store_->append_results("s1", {}, {again}, "{}"); }), "");
  const std::vector<core::TrackPoint> track = store_->load_track("s1", -1, 10);
  ASSERT_EQ(track.size(), 2u);
  EXPECT_EQ(track[0].accel_magnitude_mps2, 9.81);
}

TEST_P(StoreTest, AppendResultsAddsStepsAndTrackAndRewritesOnlyTheSummary) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  BatchWrite write = batch_write("s1", 0);
  write.new_steps = {make_step(0)};
  write.new_track_points = {make_point(100)};
  ASSERT_TRUE(store_->append_batch(write));

  store_->append_results("s1", {make_step(1), make_step(2)}, {make_point(200)}, R"({"final":1})");

  EXPECT_EQ(store_->load_steps("s1", 0, 100).size(), 3u);
  EXPECT_EQ(store_->load_track("s1", 0, 100).size(), 2u);
  const SessionRecord session = *store_->find_session("alice", "s1");
  EXPECT_EQ(session.summary_json, R"({"final":1})");
  EXPECT_EQ(session.batch_count, 1);
  EXPECT_EQ(session.sample_count, 200);
  EXPECT_EQ(session.max_seq, 0);
  EXPECT_EQ(session.settings_json, R"({"mode":"default"})");
}

TEST_P(StoreTest, AppendResultsOnAMissingSessionIsAStoreError) {
  const std::string message =
      store_error([&] { store_->append_results("ghost", {make_step(0)}, {}, "{}"); });
  EXPECT_NE(message.find("append_results"), std::string::npos) << message;
  EXPECT_EQ(query_text("SELECT count(*) FROM steps"), "0");
}

TEST_P(StoreTest, ReplaceResultsSwapsStepsTrackSettingsAndSummaryAndKeepsBatches) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  BatchWrite write = batch_write("s1", 0);
  write.new_steps = {make_step(0), make_step(1), make_step(2)};
  write.new_track_points = {make_point(100), make_point(200)};
  ASSERT_TRUE(store_->append_batch(write));

  core::Step replaced = make_step(0);
  replaced.length_m = 0.8;
  store_->replace_results("s1", R"({"mode":"paper"})", {replaced}, {make_point(150)},
                          R"({"steps":1})");

  const std::vector<core::Step> steps = store_->load_steps("s1", 0, 100);
  ASSERT_EQ(steps.size(), 1u);
  EXPECT_EQ(steps[0].length_m, 0.8);
  const std::vector<core::TrackPoint> track = store_->load_track("s1", 0, 100);
  ASSERT_EQ(track.size(), 1u);
  EXPECT_EQ(track[0].t_ns, 150);
  const SessionRecord session = *store_->find_session("alice", "s1");
  EXPECT_EQ(session.settings_json, R"({"mode":"paper"})");
  EXPECT_EQ(session.summary_json, R"({"steps":1})");
  EXPECT_EQ(session.batch_count, 1);
  EXPECT_EQ(store_->load_batches("s1").size(), 1u);
}

TEST_P(StoreTest, ReplaceResultsOnAMissingSessionIsAStoreError) {
  const std::string message =
      store_error([&] { store_->replace_results("ghost", "{}", {make_step(0)}, {}, "{}"); });
  EXPECT_NE(message.find("replace_results"), std::string::npos) << message;
  EXPECT_EQ(query_text("SELECT count(*) FROM steps"), "0");
}

TEST_P(StoreTest, DeviceFieldsArePutOneAtATimePerOwnerKeepingTheOther) {
  EXPECT_FALSE(store_->find_device("alice", "pixel-7").has_value());
  store_->put_device_step_length("alice", "pixel-7", 0.72, 10);
  std::optional<DeviceRecord> found = store_->find_device("alice", "pixel-7");
  ASSERT_TRUE(found.has_value());
  EXPECT_EQ(found->owner, "alice");
  EXPECT_EQ(found->device_id, "pixel-7");
  EXPECT_EQ(found->step_length_m, 0.72);
  EXPECT_EQ(found->calibration_json, "");
  EXPECT_EQ(found->updated_at_ms, 10);
  EXPECT_FALSE(store_->find_device("bob", "pixel-7").has_value());

  store_->put_device_calibration("alice", "pixel-7", R"({"k":[1,1,1]})", 20);
  found = store_->find_device("alice", "pixel-7");
  ASSERT_TRUE(found.has_value());
  EXPECT_EQ(found->step_length_m, 0.72);
  EXPECT_EQ(found->calibration_json, R"({"k":[1,1,1]})");
  EXPECT_EQ(found->updated_at_ms, 20);

  store_->put_device_step_length("alice", "pixel-7", 0.8, 30);
  found = store_->find_device("alice", "pixel-7");
  EXPECT_EQ(found->step_length_m, 0.8);
  EXPECT_EQ(found->calibration_json, R"({"k":[1,1,1]})");
  store_->put_device_calibration("bob", "pixel-7", "{}", 40);
  EXPECT_FALSE(store_->find_device("bob", "pixel-7")->step_length_m.has_value());
  EXPECT_EQ(query_text("SELECT count(*) FROM devices"), "2");
}

TEST_P(StoreTest, PushTokensAreFoundByHashListedPerOwnerAndRevokedOnce) {
  const PushTokenRecord token{.id = "pt_1",
                              .owner = "alice",
                              .app = "sensorlogger",
                              .label = "my iPhone",
                              .token_sha256 = std::string(64, 'a'),
                              .created_at_ms = 5,
                              .revoked_at_ms = std::nullopt};
  EXPECT_TRUE(store_->create_push_token(token));
  PushTokenRecord same_hash = token;
  same_hash.id = "pt_2";
  EXPECT_FALSE(store_->create_push_token(same_hash));
  PushTokenRecord bobs = token;
  bobs.id = "pt_3";
  bobs.owner = "bob";
  bobs.token_sha256 = std::string(64, 'b');
  EXPECT_TRUE(store_->create_push_token(bobs));

  const std::optional<PushTokenRecord> found = store_->find_push_token(std::string(64, 'a'));
  ASSERT_TRUE(found.has_value());
  EXPECT_EQ(found->id, "pt_1");
  EXPECT_EQ(found->owner, "alice");
  EXPECT_EQ(found->label, "my iPhone");
  EXPECT_FALSE(found->revoked_at_ms.has_value());
  EXPECT_FALSE(store_->find_push_token(std::string(64, 'c')).has_value());
  ASSERT_EQ(store_->list_push_tokens("alice").size(), 1U);

  EXPECT_FALSE(store_->revoke_push_token("bob", "pt_1", 9));  // not bob's
  EXPECT_TRUE(store_->revoke_push_token("alice", "pt_1", 9));
  EXPECT_FALSE(store_->revoke_push_token("alice", "pt_1", 10));  // already revoked
  EXPECT_EQ(store_->find_push_token(std::string(64, 'a'))->revoked_at_ms, 9);
  EXPECT_FALSE(store_->find_push_token(std::string(64, 'b'))->revoked_at_ms.has_value());
}

TEST_P(StoreTest, PushRecordingsAreOnePerDeviceAndRemovedOnlyForTheirSession) {
  EXPECT_TRUE(store_->list_push_recordings().empty());
  store_->put_push_recording({"pt_1", "phone", "alice", "sl-a", std::nullopt});
  store_->put_push_recording({"pt_1", "phone", "alice", "sl-b", 42});  // the device's next one
  store_->put_push_recording({"pt_2", "phone", "bob", "sl-c", 7});
  reopen();
  std::vector<PushRecordingRecord> open = store_->list_push_recordings();
  ASSERT_EQ(open.size(), 2u);
  EXPECT_EQ(open[0].token_id, "pt_1");
  EXPECT_EQ(open[0].device_id, "phone");
  EXPECT_EQ(open[0].owner, "alice");
  EXPECT_EQ(open[0].session_id, "sl-b");
  EXPECT_EQ(open[0].first_t_ns, 42);
  EXPECT_EQ(open[1].session_id, "sl-c");

  store_->delete_push_recording("pt_1", "phone", "sl-a");  // replaced already: nothing
  EXPECT_EQ(store_->list_push_recordings().size(), 2u);
  store_->delete_push_recording("pt_1", "phone", "sl-b");
  open = store_->list_push_recordings();
  ASSERT_EQ(open.size(), 1u);
  EXPECT_EQ(open[0].session_id, "sl-c");
  store_->put_push_recording({"pt_2", "phone", "bob", "sl-d", std::nullopt});
  EXPECT_FALSE(store_->list_push_recordings().at(0).first_t_ns.has_value());
}

TEST_P(StoreTest, ReopeningAnExistingFileKeepsItsData) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  BatchWrite write = batch_write("s1", 0);
  write.new_steps = {make_step(0)};
  ASSERT_TRUE(store_->append_batch(write));
  store_->put_device_step_length("alice", "d", 0.7, 1);
  reopen();
  reopen();

  EXPECT_EQ(store_->find_session("alice", "s1")->batch_count, 1);
  EXPECT_EQ(store_->load_batches("s1").at(0).payload, payload_for(0));
  EXPECT_EQ(store_->load_steps("s1", 0, 10).size(), 1u);
  EXPECT_EQ(store_->find_device("alice", "d")->step_length_m, 0.7);
  EXPECT_EQ(schema_version(), latest_schema_version());
}

// A batch's write says how many of the session's latest steps still have no row; writing results
// (the steps behind, or all of them) clears it.
TEST_P(StoreTest, StepsBehindAreWrittenWithABatchAndClearedByTheResults) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  EXPECT_EQ(store_->find_session("alice", "s1")->steps_behind, 0);
  BatchWrite write = batch_write("s1", 0);
  write.steps_behind = 3;
  ASSERT_TRUE(store_->append_batch(write));
  reopen();
  EXPECT_EQ(store_->find_session("alice", "s1")->steps_behind, 3);
  store_->append_results("s1", {make_step(0), make_step(1), make_step(2)}, {}, "{}");
  EXPECT_EQ(store_->find_session("alice", "s1")->steps_behind, 0);
  EXPECT_EQ(store_->load_steps("s1", 0, 100).size(), 3u);
  write = batch_write("s1", 1);
  write.steps_behind = 5;
  ASSERT_TRUE(store_->append_batch(write));
  EXPECT_EQ(store_->list_sessions("alice", 10, std::nullopt).at(0).steps_behind, 5);
  store_->replace_results("s1", "{}", {make_step(0)}, {}, "{}");
  EXPECT_EQ(store_->find_session("alice", "s1")->steps_behind, 0);
}

// Writes one seq to a pipe; 0 on success.
int write_all(int fd, std::int64_t seq) {
  return write(fd, &seq, sizeof seq) == static_cast<ssize_t>(sizeof seq) ? 0 : -1;
}

// Reads seqs from a pipe until `stop_after` have arrived (then calls on_enough once) and on until
// end of file.
template <typename Fn>
std::vector<std::int64_t> read_acks(int fd, std::size_t stop_after, Fn&& on_enough) {
  std::vector<std::int64_t> acked;
  std::int64_t seq = 0;
  bool called = false;
  while (read(fd, &seq, sizeof seq) == static_cast<ssize_t>(sizeof seq)) {
    acked.push_back(seq);
    if (!called && acked.size() >= stop_after) {
      on_enough();
      called = true;
    }
  }
  return acked;
}

// Opens the store in a child process that appends batches to session "walk" from seq 0 on,
// writing each seq to `ack_fd` after append_batch returns; the child never destroys the store.
// Stops after `count` batches with _exit, or runs until killed when count is negative.
pid_t spawn_appender(const std::string& db, int ack_fd, std::int64_t count) {
  const pid_t child = fork();
  if (child != 0) return child;
  try {
    Store* store = open_store(db).release();  // deliberately never destroyed
    for (std::int64_t seq = 0; count < 0 || seq < count; ++seq) {
      BatchWrite write = batch_write("walk", seq);
      write.new_steps = {make_step(static_cast<std::uint64_t>(seq))};
      write.new_track_points = {make_point(seq + 1)};
      if (!store->append_batch(write)) _exit(3);
      if (write_all(ack_fd, seq) != 0) _exit(4);
    }
  } catch (...) {
    _exit(2);
  }
  _exit(0);
}

// Checks that every acknowledged seq is stored, whole, and that the session's counters agree with
// the batches present (no half-written transaction).
void expect_acknowledged_batches_present(Store& store, const std::vector<std::int64_t>& acked) {
  const std::vector<std::int64_t> seqs = store.batch_seqs("walk");
  for (std::int64_t seq : acked) {
    ASSERT_TRUE(std::binary_search(seqs.begin(), seqs.end(), seq)) << "lost seq " << seq;
  }
  const SessionRecord session = *store.find_session("alice", "walk");
  EXPECT_EQ(session.batch_count, static_cast<std::int64_t>(seqs.size()));
  EXPECT_EQ(store.load_steps("walk", 0, SIZE_MAX).size(), seqs.size());
  EXPECT_EQ(store.load_track("walk", 0, SIZE_MAX).size(), seqs.size());
  for (const BatchRecord& batch : store.load_batches("walk")) {
    ASSERT_EQ(batch.payload, payload_for(batch.seq));
  }
}

TEST_P(StoreTest, SigkilledProcessKeepsEveryAcknowledgedBatch) {
  ASSERT_TRUE(store_->create_session(session_record("walk")));
  store_.reset();
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t child = spawn_appender(database_->db(), fds[1], -1);
  close(fds[1]);
  ASSERT_GT(child, 0);
  // Kill it at once after the 300th acknowledgement, most likely in the middle of an append.
  const std::vector<std::int64_t> acked = read_acks(fds[0], 300, [&] { kill(child, SIGKILL); });
  close(fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "child status " << status;
  ASSERT_GE(acked.size(), 300u);

  store_ = database_->open();
  expect_acknowledged_batches_present(*store_, acked);
}

TEST_P(StoreTest, ProcessExitingWithoutClosingTheStoreKeepsEveryBatch) {
  ASSERT_TRUE(store_->create_session(session_record("walk")));
  store_.reset();
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t child = spawn_appender(database_->db(), fds[1], 100);
  close(fds[1]);
  ASSERT_GT(child, 0);
  const std::vector<std::int64_t> acked = read_acks(fds[0], SIZE_MAX, [] {});
  close(fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child status " << status;
  ASSERT_EQ(acked.size(), 100u);
  // SQLite's WAL was never checkpointed into the database by a clean close.
  if (GetParam() == Backend::kSqlite) {
    EXPECT_TRUE(std::filesystem::exists(database_->db() + "-wal"));
  }

  store_ = database_->open();
  expect_acknowledged_batches_present(*store_, acked);
  EXPECT_EQ(store_->batch_seqs("walk").size(), 100u);
}

TEST_P(StoreTest, ConcurrentAppendsToDifferentSessionsAllLand) {
  constexpr int kWriters = 4;
  constexpr std::int64_t kBatchesEach = 150;
  for (int w = 0; w < kWriters; ++w) {
    ASSERT_TRUE(store_->create_session(session_record("s" + std::to_string(w))));
  }
  std::atomic<bool> writing{true};
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int w = 0; w < kWriters; ++w) {
    threads.emplace_back([&, w] {
      const std::string id = "s" + std::to_string(w);
      for (std::int64_t seq = 0; seq < kBatchesEach; ++seq) {
        BatchWrite write = batch_write(id, seq);
        write.new_steps = {make_step(static_cast<std::uint64_t>(seq))};
        write.new_track_points = {make_point(seq + 1), make_point(seq + 2)};
        if (!store_->append_batch(write)) ++failures;
      }
    });
  }
  // Readers run alongside; each sees a session's batch count only grow.
  for (int r = 0; r < 2; ++r) {
    threads.emplace_back([&, r] {
      std::int64_t last = 0;
      const std::string id = "s" + std::to_string(r);
      while (writing) {
        const std::int64_t count = store_->find_session("alice", id)->batch_count;
        if (count < last) ++failures;
        last = count;
        store_->load_track(id, 0, 50);
      }
    });
  }
  for (int w = 0; w < kWriters; ++w) threads[static_cast<std::size_t>(w)].join();
  writing = false;
  for (std::size_t t = kWriters; t < threads.size(); ++t) threads[t].join();

  EXPECT_EQ(failures, 0);
  for (int w = 0; w < kWriters; ++w) {
    const std::string id = "s" + std::to_string(w);
    EXPECT_EQ(store_->find_session("alice", id)->batch_count, kBatchesEach);
    EXPECT_EQ(store_->batch_seqs(id).size(), static_cast<std::size_t>(kBatchesEach));
    EXPECT_EQ(store_->load_steps(id, 0, SIZE_MAX).size(), static_cast<std::size_t>(kBatchesEach));
  }
}

// More threads read at once than the pool opens connections (16): they wait their turn, and each
// gets its own session's answers.
TEST_P(StoreTest, MoreReadersThanConnectionsAllGetTheirOwnAnswers) {
  constexpr int kReaders = 40;
  for (int r = 0; r < kReaders; ++r) {
    const std::string id = "s" + std::to_string(r);
    ASSERT_TRUE(store_->create_session(session_record(id)));
    BatchWrite write = batch_write(id, r);
    write.new_track_points = {make_point(1000 + r)};
    ASSERT_TRUE(store_->append_batch(write));
  }
  std::atomic<int> wrong{0};
  std::vector<std::thread> threads;
  for (int r = 0; r < kReaders; ++r) {
    threads.emplace_back([&, r] {
      const std::string id = "s" + std::to_string(r);
      for (int i = 0; i < 50; ++i) {
        const std::optional<SessionRecord> session = store_->find_session("alice", id);
        const std::vector<core::TrackPoint> track = store_->load_track(id, -1, 10);
        if (!session || session->max_seq != r || track.size() != 1 || track[0].t_ns != 1000 + r) {
          ++wrong;
        }
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(wrong, 0);
}

TEST_P(StoreTest, ConcurrentAppendsOfTheSameSeqAcceptExactlyOne) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  constexpr int kThreads = 8;
  constexpr std::int64_t kSeqs = 40;
  std::atomic<int> accepted{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&] {
      for (std::int64_t seq = 0; seq < kSeqs; ++seq) {
        BatchWrite write = batch_write("s1", seq);
        write.new_steps = {make_step(static_cast<std::uint64_t>(seq))};
        if (store_->append_batch(write)) ++accepted;
      }
    });
  }
  for (std::thread& thread : threads) thread.join();

  EXPECT_EQ(accepted, kSeqs);
  const SessionRecord session = *store_->find_session("alice", "s1");
  EXPECT_EQ(session.batch_count, kSeqs);
  EXPECT_EQ(session.sample_count, kSeqs * 200);
  EXPECT_EQ(store_->batch_seqs("s1").size(), static_cast<std::size_t>(kSeqs));
}

TEST_P(StoreTest, AFailingAppendAmongConcurrentOnesFailsOnlyItself) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  database_->refuse_track_chunk_at(666);
  reopen();
  constexpr int kThreads = 6;
  constexpr std::int64_t kEach = 50;
  std::atomic<int> errors{0};
  std::atomic<int> wrong{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (std::int64_t i = 0; i < kEach; ++i) {
        const std::int64_t seq = t * kEach + i;
        BatchWrite write = batch_write("s1", seq);
        const bool poisoned = seq % 7 == 3;
        write.new_track_points = {make_point(poisoned ? 666 : 1000 + seq)};
        try {
          if (!store_->append_batch(write) || poisoned) ++wrong;
        } catch (const StoreError& error) {
          if (!poisoned || std::string(error.what()) != "append_batch: injected failure") ++wrong;
          ++errors;
        }
      }
    });
  }
  for (std::thread& thread : threads) thread.join();

  std::int64_t poisoned = 0;
  for (std::int64_t seq = 0; seq < kThreads * kEach; ++seq) poisoned += seq % 7 == 3 ? 1 : 0;
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(errors, poisoned);
  const std::int64_t good = kThreads * kEach - poisoned;
  EXPECT_EQ(store_->find_session("alice", "s1")->batch_count, good);
  EXPECT_EQ(store_->batch_seqs("s1").size(), static_cast<std::size_t>(good));
  EXPECT_EQ(store_->load_track("s1", 0, SIZE_MAX).size(), static_cast<std::size_t>(good));
  for (std::int64_t seq : store_->batch_seqs("s1")) EXPECT_NE(seq % 7, 3) << seq;
}

INSTANTIATE_TEST_SUITE_P(Backends, StoreTest,
                         ::testing::Values(Backend::kSqlite, Backend::kPostgres),
                         [](const ::testing::TestParamInfo<Backend>& backend) {
                           return backend.param == Backend::kSqlite ? "Sqlite" : "Postgres";
                         });

}  // namespace
}  // namespace pedonav::storage
