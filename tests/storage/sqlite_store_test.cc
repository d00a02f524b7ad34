// What only the SQLite store has: its file, the migrations of older files, the WAL and its
// checkpoints. The Store's behaviour on both backends is tested in store_test.cc.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "storage/sqlite_schema.h"
#include "storage/store.h"
#include "storage/track_chunk.h"
#include "tests/storage/store_test_data.h"

namespace pedonav::storage {
namespace {

using namespace std::string_literals;
using namespace test;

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
