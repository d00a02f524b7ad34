#pragma once

#include <libpq-fe.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace pedonav::storage::pg {

struct FinishConnection {
  void operator()(PGconn* connection) const { PQfinish(connection); }
};
struct ClearResult {
  void operator()(PGresult* result) const { PQclear(result); }
};
using ConnectionPtr = std::unique_ptr<PGconn, FinishConnection>;
using ResultPtr = std::unique_ptr<PGresult, ClearResult>;

// The parameters of one statement, every one sent in binary (network byte order), so a double
// and a bytea payload arrive bit for bit with no text conversion. Text and bytes are not copied:
// they must outlive the call that sends them. Arrays (one-dimensional, no NULLs) let one
// statement write a batch's rows (unnest).
class Params {
 public:
  Params& bigint(std::int64_t value);
  Params& float8(double value);
  Params& text(std::string_view value);
  Params& bytea(std::string_view value);
  Params& optional_bigint(std::optional<std::int64_t> value);
  Params& optional_float8(std::optional<double> value);
  Params& bigint_array(std::span<const std::int64_t> values);
  Params& float8_array(std::span<const double> values);
  Params& bytea_array(std::span<const std::string> values);

 private:
  friend class Connection;
  struct Value {
    Oid type = 0;
    bool is_null = false;
    std::string_view external;  // text and bytes: the caller's
    std::string owned;          // numbers and arrays, encoded here
  };
  Params& add_owned(Oid type, std::string bytes);
  std::vector<Value> values_;
};

// A statement's result rows, every column in binary. Columns are read by type: bigint (also
// integer), float8, text, bytea; a NULL reads as 0, NaN, "" or nullopt.
class Result {
 public:
  explicit Result(ResultPtr result) : result_(std::move(result)) {}
  int rows() const { return PQntuples(result_.get()); }
  // Rows an INSERT, UPDATE or DELETE changed.
  std::int64_t changes() const;
  bool is_null(int row, int column) const { return PQgetisnull(result_.get(), row, column) != 0; }
  std::int64_t integer(int row, int column) const;
  double real(int row, int column) const;
  std::optional<std::int64_t> optional_integer(int row, int column) const;
  std::optional<double> optional_real(int row, int column) const;
  std::string_view bytes(int row, int column) const;  // valid while the Result lives
  std::string text(int row, int column) const { return std::string(bytes(row, column)); }

 private:
  ResultPtr result_;
};

// One libpq connection and its prepared statements, used by one thread at a time. Every failure
// throws StoreError "operation: message"; `operation` names the Store method in progress and must
// point at a string that outlives the call (a literal). Messages name the server (user, host,
// port, database), never the password.
class Connection {
 public:
  Connection(const std::string& uri, std::string_view operation_name);
  Connection(const Connection&) = delete;  // libpq holds its address (the notice receiver)
  Connection& operator=(const Connection&) = delete;

  // Prepared on this connection at its first use; `sql` is the address of a constant: the key.
  Result run(const char* sql, const Params& params = Params());
  // A script without parameters (migrations), not prepared.
  void exec(const char* sql);
  // False once the connection to the server is lost (or the server said it ends it): it is then
  // discarded, never reused.
  bool ok() const { return !server_ended_ && PQstatus(connection_.get()) == CONNECTION_OK; }
  // Reads what the server sent while the connection sat idle, without waiting: a server that
  // restarted or ended this session said so (FATAL) or closed the socket. Then false.
  bool still_open();
  // The transaction state libpq tracks (PQTRANS_IDLE outside one).
  PGTransactionStatusType transaction_status() const {
    return PQtransactionStatus(connection_.get());
  }
  // "user@host:port/dbname", for messages.
  const std::string& server() const { return server_; }

  std::string_view operation;

 private:
  static void on_notice(void* self, const PGresult* notice);
  [[noreturn]] void fail(const PGresult* result) const;
  Result checked(ResultPtr result) const;

  ConnectionPtr connection_;
  std::string server_;
  bool server_ended_ = false;
  std::unordered_map<const char*, std::string> prepared_;  // sql -> statement name
};

// A libpq URI with its password taken out ("postgresql://user@host:port/dbname"), for logs.
std::string describe_uri(const std::string& uri);

}  // namespace pedonav::storage::pg
