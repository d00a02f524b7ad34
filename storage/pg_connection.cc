#include "storage/pg_connection.h"

#include <bit>
#include <cstring>
#include <limits>
#include <string>

#include "storage/store.h"

namespace pedonav::storage::pg {
namespace {

// The type OIDs of PostgreSQL's catalog (catalog/pg_type_d.h, a server header libpq-dev lacks).
constexpr Oid kBigint = 20;
constexpr Oid kFloat8 = 701;
constexpr Oid kText = 25;
constexpr Oid kBytea = 17;
// A server that does not answer a connection within this long fails the call (libpq's default is
// to wait forever).
constexpr const char* kConnectTimeoutS = "5";
// A server that stops acknowledging what was sent (a host gone, a network cut) fails the call
// after this long instead of leaving it blocked until the kernel's TCP timeout (~15 minutes).
constexpr const char* kTcpUserTimeoutMs = "10000";

constexpr Oid kBigintArray = 1016;
constexpr Oid kFloat8Array = 1022;
constexpr Oid kByteaArray = 1001;

std::uint32_t checked_length(std::size_t size) {
  if (size > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    throw StoreError("a parameter of " + std::to_string(size) + " bytes is too large");
  }
  return static_cast<std::uint32_t>(size);
}

void append_big_endian(std::string& out, std::uint64_t value, std::size_t bytes) {
  for (std::size_t i = bytes; i-- > 0;) {
    out.push_back(static_cast<char>(static_cast<unsigned char>(value >> (8 * i))));
  }
}

// The binary array format (array_recv): dimensions, a has-NULLs flag, the element type, then
// each dimension's length and lower bound; then each element as its length and bytes. An empty
// array has no dimension.
std::string array_header(Oid element_type, std::size_t count) {
  std::string header;
  append_big_endian(header, count == 0 ? 0 : 1, 4);
  append_big_endian(header, 0, 4);
  append_big_endian(header, element_type, 4);
  if (count > 0) {
    append_big_endian(header, checked_length(count), 4);
    append_big_endian(header, 1, 4);
  }
  return header;
}

std::uint64_t from_big_endian(std::string_view bytes) {
  std::uint64_t value = 0;
  for (const char byte : bytes) value = (value << 8) | static_cast<unsigned char>(byte);
  return value;
}

// libpq's messages end with a newline and may span lines.
std::string one_line(const char* message) {
  std::string line = message != nullptr ? message : "";
  while (!line.empty() && (line.back() == '\n' || line.back() == ' ')) line.pop_back();
  for (char& c : line) {
    if (c == '\n') c = ' ';
  }
  return line;
}

// The value of `keyword` in a libpq URI or connection string; "" when absent or unparsable.
std::string uri_option(const std::string& uri, std::string_view keyword) {
  char* error = nullptr;
  PQconninfoOption* options = PQconninfoParse(uri.c_str(), &error);
  PQfreemem(error);
  std::string value;
  for (PQconninfoOption* option = options; option != nullptr && option->keyword != nullptr;
       ++option) {
    if (keyword == option->keyword && option->val != nullptr) value = option->val;
  }
  PQconninfoFree(options);
  return value;
}

// A message about `uri` with its password, should libpq have quoted it, masked.
std::string without_password(std::string message, const std::string& uri) {
  const std::string password = uri_option(uri, "password");
  if (password.empty()) return message;
  for (std::size_t at = message.find(password); at != std::string::npos;
       at = message.find(password, at)) {
    message.replace(at, password.size(), "***");
  }
  return message;
}

std::string server_of(PGconn* connection) {
  auto or_empty = [](const char* s) { return std::string(s != nullptr ? s : ""); };
  return or_empty(PQuser(connection)) + "@" + or_empty(PQhost(connection)) + ":" +
         or_empty(PQport(connection)) + "/" + or_empty(PQdb(connection));
}

}  // namespace

Params& Params::add_owned(Oid type, std::string bytes) {
  values_.push_back(
      Value{.type = type, .is_null = false, .external = {}, .owned = std::move(bytes)});
  return *this;
}

Params& Params::bigint(std::int64_t value) {
  std::string bytes;
  append_big_endian(bytes, static_cast<std::uint64_t>(value), 8);
  return add_owned(kBigint, std::move(bytes));
}
Params& Params::float8(double value) {
  std::string bytes;
  append_big_endian(bytes, std::bit_cast<std::uint64_t>(value), 8);
  return add_owned(kFloat8, std::move(bytes));
}
Params& Params::text(std::string_view value) {
  values_.push_back(Value{.type = kText, .is_null = false, .external = value, .owned = {}});
  return *this;
}
Params& Params::bytea(std::string_view value) {
  values_.push_back(Value{.type = kBytea, .is_null = false, .external = value, .owned = {}});
  return *this;
}
Params& Params::optional_bigint(std::optional<std::int64_t> value) {
  if (value) return bigint(*value);
  values_.push_back(Value{.type = kBigint, .is_null = true, .external = {}, .owned = {}});
  return *this;
}
Params& Params::optional_float8(std::optional<double> value) {
  if (value) return float8(*value);
  values_.push_back(Value{.type = kFloat8, .is_null = true, .external = {}, .owned = {}});
  return *this;
}

Params& Params::bigint_array(std::span<const std::int64_t> values) {
  std::string bytes = array_header(kBigint, values.size());
  for (const std::int64_t value : values) {
    append_big_endian(bytes, 8, 4);
    append_big_endian(bytes, static_cast<std::uint64_t>(value), 8);
  }
  return add_owned(kBigintArray, std::move(bytes));
}
Params& Params::float8_array(std::span<const double> values) {
  std::string bytes = array_header(kFloat8, values.size());
  for (const double value : values) {
    append_big_endian(bytes, 8, 4);
    append_big_endian(bytes, std::bit_cast<std::uint64_t>(value), 8);
  }
  return add_owned(kFloat8Array, std::move(bytes));
}
Params& Params::bytea_array(std::span<const std::string> values) {
  std::string bytes = array_header(kBytea, values.size());
  for (const std::string& value : values) {
    append_big_endian(bytes, checked_length(value.size()), 4);
    bytes += value;
  }
  return add_owned(kByteaArray, std::move(bytes));
}

std::int64_t Result::changes() const {
  const char* tuples = PQcmdTuples(result_.get());
  return tuples != nullptr && *tuples != '\0' ? std::stoll(tuples) : 0;
}

// Binary integers are big-endian two's complement of 2, 4 or 8 bytes (smallint, integer, bigint).
std::int64_t Result::integer(int row, int column) const {
  const std::string_view value = bytes(row, column);
  if (value.empty()) return 0;
  const std::uint64_t bits = from_big_endian(value);
  const std::size_t unused = 64 - 8 * value.size();
  return static_cast<std::int64_t>(bits << unused) >> unused;  // sign-extended
}

double Result::real(int row, int column) const {
  if (is_null(row, column)) return std::numeric_limits<double>::quiet_NaN();
  return std::bit_cast<double>(from_big_endian(bytes(row, column)));
}

std::optional<std::int64_t> Result::optional_integer(int row, int column) const {
  if (is_null(row, column)) return std::nullopt;
  return integer(row, column);
}

std::optional<double> Result::optional_real(int row, int column) const {
  if (is_null(row, column)) return std::nullopt;
  return real(row, column);
}

std::string_view Result::bytes(int row, int column) const {
  if (is_null(row, column)) return {};
  return {PQgetvalue(result_.get(), row, column),
          static_cast<std::size_t>(PQgetlength(result_.get(), row, column))};
}

// Options before "dbname" are defaults the URI overrides (expand_dbname): the URI's own
// connect_timeout, tcp_user_timeout or application_name wins.
Connection::Connection(const std::string& uri, std::string_view operation_name)
    : operation(operation_name) {
  const char* keywords[] = {"connect_timeout", "tcp_user_timeout", "fallback_application_name",
                            "dbname", nullptr};
  const char* values[] = {kConnectTimeoutS, kTcpUserTimeoutMs, "pedonav", uri.c_str(), nullptr};
  connection_.reset(PQconnectdbParams(keywords, values, 1));
  if (!connection_) throw StoreError(std::string(operation) + ": out of memory");
  server_ = server_of(connection_.get());
  PQsetNoticeReceiver(connection_.get(), &Connection::on_notice, this);
  if (!ok()) {
    throw StoreError(without_password(std::string(operation) + ": cannot connect to postgresql " +
                                          server_ + ": " +
                                          one_line(PQerrorMessage(connection_.get())),
                                      uri));
  }
}

// Notices ("relation already exists, skipping") are not errors and are dropped. A FATAL one
// arrives when the server ends an idle session (a shutdown, pg_terminate_backend): libpq hands it
// here rather than failing the connection, which would then fail the next statement.
void Connection::on_notice(void* self, const PGresult* notice) {
  const char* severity = PQresultErrorField(notice, PG_DIAG_SEVERITY_NONLOCALIZED);
  if (severity != nullptr &&
      (std::strcmp(severity, "FATAL") == 0 || std::strcmp(severity, "PANIC") == 0)) {
    static_cast<Connection*>(self)->server_ended_ = true;
  }
}

// PQisBusy parses what PQconsumeInput read, which hands a FATAL message to on_notice.
bool Connection::still_open() {
  if (PQconsumeInput(connection_.get()) != 1) return false;
  PQisBusy(connection_.get());
  return ok();
}

void Connection::fail(const PGresult* result) const {
  const char* primary =
      result != nullptr ? PQresultErrorField(result, PG_DIAG_MESSAGE_PRIMARY) : nullptr;
  const std::string message =
      primary != nullptr ? std::string(primary) : one_line(PQerrorMessage(connection_.get()));
  if (!ok()) {
    throw StoreError(std::string(operation) + ": lost the connection to postgresql " + server_ +
                     ": " + message);
  }
  throw StoreError(std::string(operation) + ": " + message);
}

Result Connection::checked(ResultPtr result) const {
  const ExecStatusType status = PQresultStatus(result.get());
  if (!result || (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK)) fail(result.get());
  return Result(std::move(result));
}

Result Connection::run(const char* sql, const Params& params) {
  const auto count = static_cast<int>(params.values_.size());
  auto found = prepared_.find(sql);
  if (found == prepared_.end()) {
    std::vector<Oid> types;
    for (const Params::Value& value : params.values_) types.push_back(value.type);
    const std::string name = "p" + std::to_string(prepared_.size());
    checked(ResultPtr(PQprepare(connection_.get(), name.c_str(), sql, count, types.data())));
    found = prepared_.emplace(sql, name).first;
  }
  std::vector<const char*> data;
  std::vector<int> lengths;
  const std::vector<int> binary(params.values_.size(), 1);
  for (const Params::Value& value : params.values_) {
    const std::string_view bytes =
        value.owned.empty() ? value.external : std::string_view(value.owned);
    data.push_back(value.is_null ? nullptr : (bytes.empty() ? "" : bytes.data()));
    lengths.push_back(static_cast<int>(checked_length(bytes.size())));
  }
  return checked(ResultPtr(PQexecPrepared(connection_.get(), found->second.c_str(), count,
                                          data.data(), lengths.data(), binary.data(), 1)));
}

void Connection::exec(const char* sql) { checked(ResultPtr(PQexec(connection_.get(), sql))); }

std::string describe_uri(const std::string& uri) {
  return "postgresql://" + uri_option(uri, "user") + "@" + uri_option(uri, "host") + ":" +
         uri_option(uri, "port") + "/" + uri_option(uri, "dbname");
}

}  // namespace pedonav::storage::pg
