// The store after its database file fails to be written back (a VFS shim that drops the file's
// writes and fails its sync, as a disk whose write-back fails does): the checkpointer's pass has
// counted frames as copied whose pages never reached the file, so no later pass may restart the
// WAL over them. The store refuses writes and is unready, closes without a checkpoint, and the next
// process recovers every committed batch from the WAL, byte for byte.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "storage/store.h"
#include "tests/storage/failing_vfs.h"

namespace pedonav::storage {
namespace {

BatchWrite batch(std::int64_t seq) {
  BatchWrite write;
  write.session_id = "walk";
  // ~5 pages a batch: the checkpointer's first pass comes after ~200 of them.
  write.batch = {seq, 500, 0,
                 std::string(16'500, static_cast<char>('a' + seq % 26)) + std::to_string(seq)};
  write.summary_json = "{}";
  return write;
}

TEST(SqliteDiskFailureTest, AFailedWriteBackStopsWritesAndLosesNoCommittedBatch) {
  testing::FailingVfs::install();
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("pedonav_disk_failure_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "pedonav.db").string();

  std::int64_t acknowledged = 0;
  {
    const std::unique_ptr<Store> store = open_sqlite_store(path);
    ASSERT_TRUE(store->create_session({.id = "walk",
                                       .owner = "",
                                       .device_id = "",
                                       .name = "",
                                       .created_at_ms = 0,
                                       .settings_json = "{}",
                                       .summary_json = "{}",
                                       .batch_count = 0,
                                       .sample_count = 0,
                                       .max_seq = -1,
                                       .steps_behind = 0}));
    for (; acknowledged < 10; ++acknowledged) ASSERT_TRUE(store->append_batch(batch(acknowledged)));

    testing::FailingVfs::arm(true);
    // Batches go on into the WAL until the checkpointer's pass fails.
    constexpr std::int64_t kMaxBatches = 3000;  // ~50 MB; the first pass comes after ~200
    while (store->ping() && acknowledged < kMaxBatches) {
      try {
        if (store->append_batch(batch(acknowledged))) ++acknowledged;
      } catch (const StoreError&) {
        break;
      }
    }
    ASSERT_FALSE(store->ping()) << acknowledged << " batches and the store is still ready";
    EXPECT_GT(testing::FailingVfs::failed_syncs(), 0);
    // The file works again (Linux reports a write-back error once per open file): the store still
    // refuses, where carrying on would let the writer's next complete pass restart the WAL.
    testing::FailingVfs::arm(false);
    EXPECT_THROW(store->append_batch(batch(acknowledged)), StoreError);
    EXPECT_THROW(store->append_results("walk", {}, {}, "{}"), StoreError);
    EXPECT_FALSE(store->ping());
  }

  {
    // The next process: every acknowledged batch, byte for byte.
    const std::unique_ptr<Store> store = open_sqlite_store(path);
    EXPECT_TRUE(store->ping());
    const std::vector<BatchRecord> stored = store->load_batches("walk");
    ASSERT_EQ(static_cast<std::int64_t>(stored.size()), acknowledged);
    for (std::int64_t seq = 0; seq < acknowledged; ++seq) {
      EXPECT_EQ(stored[static_cast<std::size_t>(seq)].payload, batch(seq).batch.payload) << seq;
    }
    EXPECT_TRUE(store->append_batch(batch(acknowledged)));
  }
  // And the file, checkpointed at that close, is sound.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* check = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &check, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(check), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(check, 0)), "ok");
  sqlite3_finalize(check);
  sqlite3_close(db);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace pedonav::storage
