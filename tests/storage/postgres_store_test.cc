// What only the PostgreSQL store has: the choice by URI, messages without the password, the schema
// version table, and a connection the server drops. The Store's behaviour on both backends is
// tested in store_test.cc.
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "storage/open_store.h"
#include "storage/postgres_schema.h"
#include "storage/store.h"
#include "tests/storage/store_test_data.h"
#include "tests/storage/test_database.h"

namespace pedonav::storage {
namespace {

using namespace test;

// Port 1 on the loopback refuses at once: no server needed.
constexpr const char* kUnreachable =
    "postgresql://walker:s3cret-pw@127.0.0.1:1/walks?connect_timeout=2";

TEST(PostgresStoreSelectionTest, OnlyPostgresUrisArePostgres) {
  EXPECT_TRUE(is_postgres_uri("postgresql://db.example/pedonav"));
  EXPECT_TRUE(is_postgres_uri("postgres://u@h:5432/d?sslmode=require"));
  EXPECT_FALSE(is_postgres_uri("pedonav.db"));
  EXPECT_FALSE(is_postgres_uri("/var/lib/postgresql://odd.db"));
  EXPECT_FALSE(is_postgres_uri(":memory:"));
  EXPECT_EQ(describe_db("/data/pedonav.db"), "/data/pedonav.db");
}

TEST(PostgresStoreSelectionTest, AnUnreachableServerIsAStoreErrorNamingItButNotThePassword) {
  const std::string message = store_error([] { open_store(kUnreachable); });
  EXPECT_NE(message.find("open postgresql"), std::string::npos) << message;
  EXPECT_NE(message.find("walker@127.0.0.1:1/walks"), std::string::npos) << message;
  EXPECT_EQ(message.find("s3cret-pw"), std::string::npos) << message;
  EXPECT_EQ(describe_db(kUnreachable), "postgresql://walker@127.0.0.1:1/walks");
}

// A fresh database on the server of PEDONAV_TEST_POSTGRES; skipped without one.
class PostgresStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!postgres_test_server()) GTEST_SKIP() << kNoPostgres;
    database_ = std::make_unique<TestDatabase>(Backend::kPostgres, "postgres");
  }

  // Ends every connection to the test's database but the asking one, and waits until their
  // processes have exited: what a server restart or a failover does to the store's pool.
  void drop_the_stores_connections() const {
    database_->exec_on_server(
        "SELECT pg_terminate_backend(pid, 10000) FROM pg_stat_activity WHERE datname = '" +
        database_->name() + "' AND pid <> pg_backend_pid()");
  }

  std::unique_ptr<TestDatabase> database_;
};

TEST_F(PostgresStoreTest, AFreshDatabaseGetsEveryTableAtTheLatestVersion) {
  const std::unique_ptr<Store> store = database_->open();
  EXPECT_EQ(database_->query_text("SELECT version FROM schema_version"),
            std::to_string(postgres_migrations().size()));
  EXPECT_EQ(database_->query_text(
                "SELECT count(*) FROM information_schema.tables WHERE table_name IN "
                "('sessions', 'batches', 'steps', 'track_chunks', 'devices', 'push_tokens', "
                "'push_recordings')"),
            "7");
  EXPECT_TRUE(store->ping());
}

TEST_F(PostgresStoreTest, ReplicasOpeningOneNewDatabaseAtOnceMigrateItOnce) {
  std::vector<std::thread> replicas;
  std::vector<std::string> errors(4);
  for (std::size_t r = 0; r < errors.size(); ++r) {
    replicas.emplace_back([&, r] {
      try {
        open_store(database_->db());
      } catch (const StoreError& error) {
        errors[r] = error.what();
      }
    });
  }
  for (std::thread& replica : replicas) replica.join();
  for (const std::string& error : errors) EXPECT_EQ(error, "");
  EXPECT_EQ(database_->query_text("SELECT count(*) FROM schema_version"), "1");
}

TEST_F(PostgresStoreTest, ADatabaseOfANewerSchemaIsRefused) {
  open_store(database_->db());
  database_->exec("UPDATE schema_version SET version = 99");
  const std::string message = store_error([&] { open_store(database_->db()); });
  EXPECT_NE(message.find("schema version 99"), std::string::npos) << message;
}

TEST_F(PostgresStoreTest, ConnectionsTheServerDroppedAreReplacedWithoutAFailedCall) {
  const std::unique_ptr<Store> store = database_->open();
  ASSERT_TRUE(store->create_session(session_record("s1")));
  drop_the_stores_connections();
  EXPECT_TRUE(store->append_batch(batch_write("s1", 0)));
  drop_the_stores_connections();
  EXPECT_EQ(store->find_session("alice", "s1")->batch_count, 1);
}

TEST_F(PostgresStoreTest, AnUnreachableDatabaseIsAStoreErrorUntilItIsBack) {
  const std::unique_ptr<Store> store = database_->open();
  ASSERT_TRUE(store->create_session(session_record("s1")));
  database_->exec_on_server("ALTER DATABASE " + database_->name() + " ALLOW_CONNECTIONS false");
  drop_the_stores_connections();

  const std::string message = store_error([&] { store->append_batch(batch_write("s1", 0)); });
  EXPECT_NE(message.find("append_batch"), std::string::npos) << message;
  EXPECT_NE(message.find(database_->name()), std::string::npos) << message;
  EXPECT_FALSE(store->ping());

  database_->exec_on_server("ALTER DATABASE " + database_->name() + " ALLOW_CONNECTIONS true");
  EXPECT_TRUE(store->ping());
  EXPECT_TRUE(store->append_batch(batch_write("s1", 0)));
  EXPECT_EQ(store->find_session("alice", "s1")->batch_count, 1);
}

}  // namespace
}  // namespace pedonav::storage
