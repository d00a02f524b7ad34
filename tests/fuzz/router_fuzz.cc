// The request path and query routing: api::Router with the real routes (api/routes.h) over a real
// SessionService on SQLite, called without sockets as tests/api/service_fixture.h does. An input
// is up to kMaxRequests requests separated by a line "~~~", each written as
//
//   METHOD /path?name=value&name=value
//   Header-Name: value
//
//   body
//
// A multipart/form-data body is given as members (tests/fuzz/fuzz_files.h: "== accelerometer"
// then the part). No response may be a 5xx: the service must answer every request it can parse
// with 2xx, or a problem it explains (4xx). The sessions an input creates are deleted after it.
//
// The regression that target found first (tests/fuzz/regressions/router): a problem quoting half a
// UTF-8 character threw out of Router::handle; now every response is serialised with bad bytes
// replaced, and text from the client is passed through as it came.
#include <cctype>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "api/api_keys.h"
#include "api/metrics.h"
#include "api/router.h"
#include "api/routes.h"
#include "service/session_service.h"
#include "storage/store.h"
#include "tests/fuzz/fuzz_files.h"

namespace pedonav::fuzz {
namespace {

constexpr std::size_t kMaxRequests = 8;

std::string lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

std::string_view take_line(std::string_view& text) {
  const std::size_t end = text.find('\n');
  const std::string_view line = text.substr(0, end);
  text = end == std::string_view::npos ? std::string_view() : text.substr(end + 1);
  return line;
}

api::Request parse_request(std::string_view text) {
  api::Request request;
  const std::string start = std::string(take_line(text));
  const std::size_t space = start.find(' ');
  request.method = start.substr(0, space);
  const std::string target = space == std::string::npos ? "" : start.substr(space + 1);
  const std::size_t question = target.find('?');
  request.path = target.substr(0, question);
  std::string_view query = question == std::string::npos
                               ? std::string_view()
                               : std::string_view(target).substr(question + 1);
  while (!query.empty()) {
    const std::size_t amp = query.find('&');
    const std::string_view pair = query.substr(0, amp);
    const std::size_t eq = pair.find('=');
    request.query.emplace(std::string(pair.substr(0, eq)),
                          eq == std::string_view::npos ? "" : std::string(pair.substr(eq + 1)));
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
  }
  for (std::string_view line = take_line(text); !line.empty(); line = take_line(text)) {
    const std::size_t colon = line.find(':');
    std::string_view value = colon == std::string_view::npos ? "" : line.substr(colon + 1);
    while (value.starts_with(' ')) value.remove_prefix(1);
    request.headers[lower(std::string(line.substr(0, colon)))] = std::string(value);
  }
  const std::string content_type = request.header("content-type").value_or("");
  request.content_type = lower(content_type.substr(0, content_type.find(';')));
  while (request.content_type.ends_with(' ')) request.content_type.pop_back();
  if (request.content_type == "multipart/form-data") {
    for (Member& part : split_members(text)) {
      api::add_uploaded_file(request, part.name, part.content);
    }
  } else {
    request.body = std::string(text);
  }
  return request;
}

// The service, its store and the routes, opened once per process on a scratch SQLite file.
struct Service {
  Service()
      : store(storage::open_sqlite_store((scratch_dir() / "router.db").string())),
        sessions(*store, service::ServiceLimits{}, [] { return 1'700'000'000'000; }),
        push(
            *store, sessions, [] { return 1'700'000'000'000; }, std::chrono::minutes(2)) {
    api::mount_routes(router, {sessions, push, metrics, keys, [this] { return store->ping(); }});
  }

  void delete_all_sessions() {
    for (const service::SessionInfo& session :
         sessions.list_sessions("", 500, std::nullopt).sessions) {
      sessions.delete_session("", session.id);
    }
  }

  api::ApiKeys keys;
  api::Metrics metrics;
  std::unique_ptr<storage::Store> store;
  service::SessionService sessions;
  service::PushService push;
  api::Router router;
};

}  // namespace
}  // namespace pedonav::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pedonav;
  static fuzz::Service* service = new fuzz::Service();  // lives until exit, never destroyed
  std::string_view input(reinterpret_cast<const char*>(data), size);
  for (std::size_t n = 0; n < fuzz::kMaxRequests && !input.empty(); ++n) {
    const std::size_t end = input.find("\n~~~\n");
    const api::Request request = fuzz::parse_request(input.substr(0, end));
    input = end == std::string_view::npos ? std::string_view() : input.substr(end + 5);
    const api::Response response = service->router.handle(request);
    if (response.status >= 500) {
      std::fprintf(stderr, "%s %s answered %d: %s\n", request.method.c_str(), request.path.c_str(),
                   response.status, response.body.c_str());
      std::abort();
    }
    // A Server-Sent Events stream whose client has gone at once: it must return.
    if (response.stream) response.stream([](std::string_view) { return false; });
  }
  service->delete_all_sessions();
  return 0;
}
