#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "storage/sqlite_schema.h"
#include "storage/store.h"
#include "storage/track_chunk.h"

namespace pedonav::storage {
namespace {

using namespace std::string_literals;

SessionRecord session_record(const std::string& id, const std::string& owner = "alice",
                             std::int64_t created_at_ms = 1000) {
  SessionRecord session;
  session.id = id;
  session.owner = owner;
  session.device_id = "pixel-7";
  session.name = "walk " + id;
  session.created_at_ms = created_at_ms;
  session.settings_json = R"({"mode":"default"})";
  session.summary_json = "{}";
  return session;
}

core::Step make_step(std::uint64_t index) {
  core::Step step;
  step.index = index;
  step.t_ns = 1'000'000'000 + static_cast<std::int64_t>(index) * 550'000'000;
  step.length_m = 0.75;
  step.heading_rad = 0.01 * static_cast<double>(index);
  step.position_m = {0.1 * static_cast<double>(index), 0.75 * static_cast<double>(index + 1)};
  return step;
}

core::TrackPoint make_point(std::int64_t t_ns) {
  core::TrackPoint point;
  point.t_ns = t_ns;
  point.heading_rad = 1.0e-9 * static_cast<double>(t_ns);
  point.position_m = {1.5, -2.25};
  point.ins_position_m = {3.0, 4.0, -5.0};
  point.ins_velocity_mps = {0.5, -0.25, 0.125};
  point.accel_magnitude_mps2 = 9.81;
  return point;
}

// A ~7 KB payload whose bytes depend on seq, with NULs in it.
std::string payload_for(std::int64_t seq) {
  std::string payload(7000, '\0');
  for (std::size_t i = 0; i < payload.size(); ++i) {
    payload[i] = static_cast<char>((static_cast<std::size_t>(seq) * 31 + i * 7) % 256);
  }
  return payload;
}

BatchWrite batch_write(const std::string& session_id, std::int64_t seq) {
  BatchWrite write;
  write.session_id = session_id;
  write.batch.seq = seq;
  write.batch.sample_count = 200;
  write.batch.received_at_ms = 5000 + seq;
  write.batch.payload = payload_for(seq);
  write.summary_json = R"({"batches_seen":)" + std::to_string(seq) + "}";
  return write;
}

// The track table of schema versions 1 to 3, as version 1's shipped script creates it, to make a
// file of those versions.
std::string version1_track_points() {
  const std::string script = sqlite_migrations()[0];
  const std::size_t from = script.find("CREATE TABLE track_points");
  return script.substr(from, script.find(';', from) + 1 - from);
}

// The first column of the first row of `sql`, as text, read with a connection of the test's own.
std::string query_text(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr), SQLITE_OK);
  sqlite3_stmt* statement = nullptr;
  std::string value;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &statement, nullptr) == SQLITE_OK &&
      sqlite3_step(statement) == SQLITE_ROW) {
    const unsigned char* text = sqlite3_column_text(statement, 0);
    if (text != nullptr) value = reinterpret_cast<const char*>(text);
  } else {
    ADD_FAILURE() << sql << ": " << sqlite3_errmsg(db);
  }
  sqlite3_finalize(statement);
  sqlite3_close(db);
  return value;
}

void exec_sql(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr), SQLITE_OK);
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK)
      << sql << ": " << sqlite3_errmsg(db);
  sqlite3_close(db);
}

// The StoreError that fn throws; the test fails when it throws none.
template <typename Fn>
std::string store_error(Fn&& fn) {
  try {
    fn();
  } catch (const StoreError& error) {
    return error.what();
  }
  ADD_FAILURE() << "expected a StoreError";
  return "";
}

// Each test gets a fresh directory with a database file in it.
class SqliteStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           ("pedonav_storage_"s + info->name() + "_" + std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "pedonav.db").string();
    store_ = open_sqlite_store(path_);
  }
  void TearDown() override {
    store_.reset();
    std::filesystem::remove_all(dir_);
  }

  void reopen() {
    store_.reset();
    store_ = open_sqlite_store(path_);
  }

  std::filesystem::path dir_;
  std::string path_;
  std::unique_ptr<Store> store_;
};

std::vector<std::string> ids_of(const std::vector<SessionRecord>& sessions) {
  std::vector<std::string> ids;
  for (const SessionRecord& session : sessions) ids.push_back(session.id);
  return ids;
}

TEST_F(SqliteStoreTest, FindReturnsTheCreatedSessionWithEveryField) {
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

TEST_F(SqliteStoreTest, CreateRejectsAnExistingIdEvenForAnotherOwner) {
  ASSERT_TRUE(store_->create_session(session_record("s1", "alice")));
  SessionRecord again = session_record("s1", "bob");
  again.name = "other";
  EXPECT_FALSE(store_->create_session(again));
  EXPECT_FALSE(store_->find_session("bob", "s1").has_value());
  EXPECT_EQ(store_->find_session("alice", "s1")->name, "walk s1");
}

TEST_F(SqliteStoreTest, EmptyOwnerIsAnOwnerLikeAnyOther) {
  ASSERT_TRUE(store_->create_session(session_record("s1", "")));
  EXPECT_TRUE(store_->find_session("", "s1").has_value());
  EXPECT_FALSE(store_->find_session("alice", "s1").has_value());
  EXPECT_EQ(store_->count_sessions(""), 1);
}

TEST_F(SqliteStoreTest, AnotherOwnerSeesNothing) {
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

TEST_F(SqliteStoreTest, ListIsNewestFirstWithIdBreakingTies) {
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

TEST_F(SqliteStoreTest, BeforeIdContinuesTheListPageByPage) {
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

TEST_F(SqliteStoreTest, UnknownBeforeIdGivesAnEmptyPage) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  EXPECT_TRUE(store_->list_sessions("alice", 10, "nope"s).empty());
}

TEST_F(SqliteStoreTest, DeleteRemovesTheSessionWithItsBatchesStepsAndTrack) {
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
  EXPECT_EQ(query_text(path_, "SELECT count(*) FROM batches"), "1");
  EXPECT_EQ(query_text(path_, "SELECT count(*) FROM steps"), "2");
  EXPECT_EQ(query_text(path_, "SELECT count(*) FROM track_chunks"), "1");
  EXPECT_EQ(store_->load_steps("s2", 0, 100).size(), 2u);
  EXPECT_FALSE(store_->delete_session("alice", "s1"));
}

TEST_F(SqliteStoreTest, AppendUpdatesTheSessionSummaryAndCounters) {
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

TEST_F(SqliteStoreTest, DuplicateSeqIsRejectedAndWritesNothing) {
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

TEST_F(SqliteStoreTest, AppendToAMissingSessionIsAStoreErrorAndWritesNothing) {
  const std::string message = store_error([&] { store_->append_batch(batch_write("ghost", 0)); });
  EXPECT_NE(message.find("append_batch"), std::string::npos) << message;
  EXPECT_NE(message.find("ghost"), std::string::npos) << message;
  EXPECT_EQ(query_text(path_, "SELECT count(*) FROM batches"), "0");
  // The store still works after the failure.
  ASSERT_TRUE(store_->create_session(session_record("ghost")));
  EXPECT_TRUE(store_->append_batch(batch_write("ghost", 0)));
}

TEST_F(SqliteStoreTest, AFailedAppendRollsBackEveryRowAndNamesTheCause) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  store_.reset();
  // Make the database refuse the track chunk, after the batch and its steps are inserted.
  exec_sql(path_,
           "CREATE TRIGGER refuse BEFORE INSERT ON track_chunks WHEN NEW.first_t_ns = 666 "
           "BEGIN SELECT RAISE(ABORT, 'injected failure'); END");
  store_ = open_sqlite_store(path_);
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

TEST_F(SqliteStoreTest, HasBatchIsScopedToTheSession) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  ASSERT_TRUE(store_->create_session(session_record("s2")));
  ASSERT_TRUE(store_->append_batch(batch_write("s1", 3)));
  EXPECT_TRUE(store_->has_batch("s1", 3));
  EXPECT_FALSE(store_->has_batch("s1", 4));
  EXPECT_FALSE(store_->has_batch("s2", 3));
  EXPECT_FALSE(store_->has_batch("ghost", 3));
}

TEST_F(SqliteStoreTest, BatchesComeBackInSeqOrderWhenAppendedOutOfOrder) {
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

TEST_F(SqliteStoreTest, PayloadRoundTripsByteForByteIncludingNulBytes) {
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
  EXPECT_EQ(query_text(path_, "SELECT typeof(payload) FROM batches WHERE seq = 1"), "blob");
}

TEST_F(SqliteStoreTest, StepsAndTrackPointsRoundTripEveryField) {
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

TEST_F(SqliteStoreTest, LoadStepsStartsAtSinceIndexAndStopsAtLimit) {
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

TEST_F(SqliteStoreTest, LoadTrackReturnsPointsStrictlyAfterSinceTime) {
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

TEST_F(SqliteStoreTest, LoadTrackPagesAcrossTheChunksOfManyBatches) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  for (std::int64_t seq = 0; seq < 5; ++seq) {
    BatchWrite write = batch_write("s1", seq);
    for (std::int64_t i = 0; i < 10; ++i)
      write.new_track_points.push_back(make_point(seq * 10 + i));
    ASSERT_TRUE(store_->append_batch(write));
  }
  EXPECT_EQ(query_text(path_, "SELECT count(*) FROM track_chunks"), "5");  // a row per batch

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

TEST_F(SqliteStoreTest, AWholeSessionsTrackIsStoredInChunksOfAtMost64Points) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  std::vector<core::TrackPoint> track;
  for (std::int64_t t = 0; t < 150; ++t) track.push_back(make_point(1000 + t));
  store_->replace_results("s1", "{}", {}, track, "{}");
  EXPECT_EQ(query_text(path_, "SELECT count(*) FROM track_chunks"), "3");  // 64 + 64 + 22
  EXPECT_EQ(query_text(path_, "SELECT max(length(points)) FROM track_chunks"),
            std::to_string(64 * kTrackPointBytes));
  const std::vector<core::TrackPoint> across = store_->load_track("s1", 1060, 10);
  ASSERT_EQ(across.size(), 10u);  // from the first chunk into the second
  EXPECT_EQ(across.front().t_ns, 1061);
  EXPECT_EQ(across.back().t_ns, 1070);
  EXPECT_EQ(store_->load_track("s1", -1, SIZE_MAX).size(), 150u);
  EXPECT_EQ(store_->load_track("s1", 1148, 10).size(), 1u);
}

TEST_F(SqliteStoreTest, AChunkStartingWhereOneDoesIsRefusedAndReplacesNothing) {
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

TEST_F(SqliteStoreTest, AppendResultsAddsStepsAndTrackAndRewritesOnlyTheSummary) {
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

TEST_F(SqliteStoreTest, AppendResultsOnAMissingSessionIsAStoreError) {
  const std::string message =
      store_error([&] { store_->append_results("ghost", {make_step(0)}, {}, "{}"); });
  EXPECT_NE(message.find("append_results"), std::string::npos) << message;
  EXPECT_EQ(query_text(path_, "SELECT count(*) FROM steps"), "0");
}

TEST_F(SqliteStoreTest, ReplaceResultsSwapsStepsTrackSettingsAndSummaryAndKeepsBatches) {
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

TEST_F(SqliteStoreTest, ReplaceResultsOnAMissingSessionIsAStoreError) {
  const std::string message =
      store_error([&] { store_->replace_results("ghost", "{}", {make_step(0)}, {}, "{}"); });
  EXPECT_NE(message.find("replace_results"), std::string::npos) << message;
  EXPECT_EQ(query_text(path_, "SELECT count(*) FROM steps"), "0");
}

TEST_F(SqliteStoreTest, DeviceFieldsArePutOneAtATimePerOwnerKeepingTheOther) {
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
  EXPECT_EQ(query_text(path_, "SELECT count(*) FROM devices"), "2");
}

TEST_F(SqliteStoreTest, PushTokensAreFoundByHashListedPerOwnerAndRevokedOnce) {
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

TEST_F(SqliteStoreTest, PushRecordingsAreOnePerDeviceAndRemovedOnlyForTheirSession) {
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

TEST_F(SqliteStoreTest, AFreshFileIsMigratedToTheLatestVersionInWalMode) {
  EXPECT_EQ(query_text(path_, "PRAGMA user_version"), std::to_string(sqlite_migrations().size()));
  EXPECT_EQ(query_text(path_, "PRAGMA journal_mode"), "wal");
  EXPECT_EQ(
      query_text(path_,
                 "SELECT count(*) FROM sqlite_schema WHERE name IN "
                 "('sessions', 'batches', 'steps', 'track_chunks', 'devices', 'push_tokens')"),
      "6");
  EXPECT_TRUE(store_->ping());
}

TEST_F(SqliteStoreTest, ReopeningAnExistingFileKeepsItsData) {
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
  EXPECT_EQ(query_text(path_, "PRAGMA user_version"), std::to_string(sqlite_migrations().size()));
}

TEST_F(SqliteStoreTest, VersionTwoScopesTheSessionIdsOfAnOwnerAndKeepsTheirBatches) {
  ASSERT_TRUE(store_->create_session(session_record("s1", "alice")));
  ASSERT_TRUE(store_->create_session(session_record("s2", "")));
  ASSERT_TRUE(store_->append_batch(batch_write("s1", 0)));
  store_.reset();
  exec_sql(path_, "DROP TABLE push_tokens");  // as a version 1 file held them
  exec_sql(path_, "DROP TABLE track_chunks");
  exec_sql(path_, version1_track_points());
  exec_sql(path_, "ALTER TABLE sessions DROP COLUMN steps_behind");  // added by version 5
  exec_sql(path_, "DROP TABLE push_recordings");                     // added by version 6
  exec_sql(path_, "PRAGMA user_version = 1");
  reopen();
  EXPECT_FALSE(store_->find_session("alice", "s1").has_value());
  EXPECT_EQ(store_->find_session("alice", "alice~s1")->batch_count, 1);
  EXPECT_EQ(store_->load_batches("alice~s1").at(0).payload, payload_for(0));
  EXPECT_TRUE(store_->find_session("", "s2").has_value());  // created without keys: unchanged
  EXPECT_EQ(query_text(path_, "PRAGMA user_version"), std::to_string(sqlite_migrations().size()));
}

// A batch's write says how many of the session's latest steps still have no row; writing results
// (the steps behind, or all of them) clears it.
TEST_F(SqliteStoreTest, StepsBehindAreWrittenWithABatchAndClearedByTheResults) {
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

TEST_F(SqliteStoreTest, VersionFiveGivesEverySessionItsStepsBehindAtZero) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  ASSERT_TRUE(store_->append_batch(batch_write("s1", 0)));
  store_.reset();
  exec_sql(path_, "ALTER TABLE sessions DROP COLUMN steps_behind");  // a version 4 file
  exec_sql(path_, "DROP TABLE push_recordings");
  exec_sql(path_, "PRAGMA user_version = 4");
  reopen();
  EXPECT_EQ(store_->find_session("alice", "s1")->steps_behind, 0);
  EXPECT_EQ(store_->find_session("alice", "s1")->batch_count, 1);
  EXPECT_EQ(query_text(path_, "PRAGMA user_version"), std::to_string(sqlite_migrations().size()));
}

TEST_F(SqliteStoreTest, VersionFourPacksTheTrackPointsOfEachSessionIntoChunks) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  ASSERT_TRUE(store_->create_session(session_record("s2")));
  store_.reset();
  // A version 3 file: one row per point (NULL stands for NaN), 25 points of s1 and one of s2.
  exec_sql(path_, "DROP TABLE track_chunks");
  exec_sql(path_, version1_track_points());
  std::string insert = "INSERT INTO track_points VALUES ";
  for (int i = 0; i < 25; ++i) {
    insert += "((SELECT sid FROM sessions WHERE id = 's1'), " + std::to_string(100 * i) +
              ", 0.5, " + std::to_string(i) + ".25, -1e300, NULL, 2, 3, 4, 5, 6, 9.81), ";
  }
  insert += "((SELECT sid FROM sessions WHERE id = 's2'), 7, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10), ";
  // A row of a session deleted with foreign keys off (this connection's default): left behind.
  insert += "(999, 1, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10)";
  exec_sql(path_, insert);
  exec_sql(path_, "ALTER TABLE sessions DROP COLUMN steps_behind");
  exec_sql(path_, "DROP TABLE push_recordings");
  exec_sql(path_, "PRAGMA user_version = 3");
  reopen();

  const std::vector<core::TrackPoint> track = store_->load_track("s1", -1, SIZE_MAX);
  ASSERT_EQ(track.size(), 25u);
  for (std::size_t i = 0; i < track.size(); ++i) {
    EXPECT_EQ(track[i].t_ns, 100 * static_cast<std::int64_t>(i));
    EXPECT_EQ(track[i].heading_rad, 0.5);
    EXPECT_EQ(track[i].position_m.x(), static_cast<double>(i) + 0.25);
    EXPECT_EQ(track[i].position_m.y(), -1e300);
    EXPECT_TRUE(std::isnan(track[i].ins_position_m.x()));
    EXPECT_EQ(track[i].ins_velocity_mps.z(), 6.0);
    EXPECT_EQ(track[i].accel_magnitude_mps2, 9.81);
  }
  EXPECT_EQ(store_->load_track("s1", 1050, 2).front().t_ns, 1100);
  ASSERT_EQ(store_->load_track("s2", -1, 10).size(), 1u);
  EXPECT_EQ(store_->load_track("s2", -1, 10)[0].accel_magnitude_mps2, 10.0);
  // A chunk per session here (at most 64 points each); the orphan and the old table are gone.
  EXPECT_EQ(query_text(path_, "SELECT count(*) FROM track_chunks"), "2");
  EXPECT_EQ(query_text(path_, "SELECT count(*) FROM sqlite_schema WHERE name = 'track_points'"),
            "0");
  EXPECT_EQ(query_text(path_, "PRAGMA user_version"), std::to_string(sqlite_migrations().size()));
}

TEST_F(SqliteStoreTest, AFileFromANewerSchemaIsRefused) {
  store_.reset();
  exec_sql(path_, "PRAGMA user_version = 99");
  const std::string message = store_error([&] { open_sqlite_store(path_); });
  EXPECT_NE(message.find("schema version 99"), std::string::npos) << message;
}

TEST_F(SqliteStoreTest, OpeningAPathInAMissingDirectoryIsAStoreError) {
  const std::string path = (dir_ / "missing" / "pedonav.db").string();
  const std::string message = store_error([&] { open_sqlite_store(path); });
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find("unable to open database file"), std::string::npos) << message;
}

TEST_F(SqliteStoreTest, ACorruptFileIsAStoreErrorNotACrash) {
  const std::string path = (dir_ / "garbage.db").string();
  {
    std::ofstream out(path, std::ios::binary);
    for (int i = 0; i < 8192; ++i) out.put(static_cast<char>((i * 131) % 251));
  }
  const std::string message = store_error([&] { open_sqlite_store(path); });
  EXPECT_NE(message.find("file is not a database"), std::string::npos) << message;
}

TEST_F(SqliteStoreTest, InMemoryStoreServesReadsAndWrites) {
  const std::unique_ptr<Store> memory = open_sqlite_store(":memory:");
  ASSERT_TRUE(memory->create_session(session_record("s1")));
  ASSERT_TRUE(memory->append_batch(batch_write("s1", 0)));
  EXPECT_EQ(memory->batch_seqs("s1"), (std::vector<std::int64_t>{0}));
  EXPECT_TRUE(memory->ping());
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
pid_t spawn_appender(const std::string& path, int ack_fd, std::int64_t count) {
  const pid_t child = fork();
  if (child != 0) return child;
  try {
    Store* store = open_sqlite_store(path).release();  // deliberately never destroyed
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

TEST_F(SqliteStoreTest, SigkilledProcessKeepsEveryAcknowledgedBatch) {
  ASSERT_TRUE(store_->create_session(session_record("walk")));
  store_.reset();
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t child = spawn_appender(path_, fds[1], -1);
  close(fds[1]);
  ASSERT_GT(child, 0);
  // Kill it at once after the 300th acknowledgement, most likely in the middle of an append.
  const std::vector<std::int64_t> acked = read_acks(fds[0], 300, [&] { kill(child, SIGKILL); });
  close(fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "child status " << status;
  ASSERT_GE(acked.size(), 300u);

  store_ = open_sqlite_store(path_);
  expect_acknowledged_batches_present(*store_, acked);
}

TEST_F(SqliteStoreTest, ProcessExitingWithoutClosingTheStoreKeepsEveryBatch) {
  ASSERT_TRUE(store_->create_session(session_record("walk")));
  store_.reset();
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t child = spawn_appender(path_, fds[1], 100);
  close(fds[1]);
  ASSERT_GT(child, 0);
  const std::vector<std::int64_t> acked = read_acks(fds[0], SIZE_MAX, [] {});
  close(fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child status " << status;
  ASSERT_EQ(acked.size(), 100u);
  // The WAL was never checkpointed into the database by a clean close.
  EXPECT_TRUE(std::filesystem::exists(path_ + "-wal"));

  store_ = open_sqlite_store(path_);
  expect_acknowledged_batches_present(*store_, acked);
  EXPECT_EQ(store_->batch_seqs("walk").size(), 100u);
}

TEST_F(SqliteStoreTest, ConcurrentAppendsToDifferentSessionsAllLand) {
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
TEST_F(SqliteStoreTest, MoreReadersThanConnectionsAllGetTheirOwnAnswers) {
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

TEST_F(SqliteStoreTest, ConcurrentAppendsOfTheSameSeqAcceptExactlyOne) {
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

TEST_F(SqliteStoreTest, AFailingAppendAmongConcurrentOnesFailsOnlyItself) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  store_.reset();
  exec_sql(path_,
           "CREATE TRIGGER refuse BEFORE INSERT ON track_chunks WHEN NEW.first_t_ns = 666 "
           "BEGIN SELECT RAISE(ABORT, 'injected failure'); END");
  store_ = open_sqlite_store(path_);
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

TEST_F(SqliteStoreTest, TheWalIsCheckpointedAndRestartedWhileTheStoreIsOpen) {
  ASSERT_TRUE(store_->create_session(session_record("s1")));
  const auto initial_size = std::filesystem::file_size(path_);
  // About 10 pages of 4 KB each per batch: ~110 MB of WAL if it never restarted.
  constexpr std::int64_t kBatches = 2500;
  for (std::int64_t seq = 0; seq < kBatches; ++seq) {
    BatchWrite write = batch_write("s1", seq);
    write.new_track_points = {make_point(seq + 1)};
    ASSERT_TRUE(store_->append_batch(write));
    // The checkpointer works on its own thread: let it run however loaded the machine is.
    if (seq % 250 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  constexpr auto kPayloads = static_cast<std::uintmax_t>(kBatches) * 7000;
  for (int i = 0; i < 250 && std::filesystem::file_size(path_) < initial_size + kPayloads; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_GE(std::filesystem::file_size(path_), initial_size + kPayloads);
  // It restarts at ~32 MB; anything near 110 MB means it never did.
  EXPECT_LT(std::filesystem::file_size(path_ + "-wal"), 80'000'000u);
}

}  // namespace
}  // namespace pedonav::storage
