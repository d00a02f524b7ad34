#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace pedonav::server {

// Everything `pedonav serve` needs. Each flag has a PEDONAV_* environment variable (the flag's
// name upper-cased with '-' → '_', e.g. --max-body-bytes ↔ PEDONAV_MAX_BODY_BYTES); flags win
// over the environment, the environment over these defaults.
struct ServeConfig {
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string db = "./pedonav.db";
  std::string web;                     // empty: the installed web/ folder, else ./web
  std::string api_keys_file;           // lines of id:key
  std::string api_keys;                // the same, comma-separated (PEDONAV_API_KEYS)
  bool allow_insecure_remote = false;  // listen beyond loopback without API keys
  std::size_t threads =
      1024;  // requests served at once (an SSE stream holds one); started on demand
  std::size_t max_connections = 10'000;       // open, idle ones included; capped by the fd limit
  std::size_t max_body_bytes = 16u << 20;     // batches and JSON bodies, after inflating
  std::size_t max_upload_bytes = 256u << 20;  // whole recordings
  std::size_t max_samples_per_batch = 50'000;
  std::size_t max_sessions_per_key = 10'000;
  int keep_alive_timeout_s = 10;  // idle time before a phone's connection is closed
  int header_timeout_s = 10;      // a request's headers must arrive within this (else 408)
  int read_timeout_s = 30;        // each read of a body must get bytes within this
  int push_idle_s = 120;    // a pushed recording silent this long has stopped: its session ends
  int unload_idle_s = 300;  // a session untouched this long leaves memory (the store keeps it)
  std::size_t resident_steps = 8192;  // a session in memory keeps its latest steps (older: store)
  // Open event streams, each holding a worker: in all (and never more than half of `threads`),
  // per API key, per read ticket. Beyond them: 503, 429, 429, each with Retry-After.
  std::size_t max_event_streams = 256;
  std::size_t max_event_streams_per_key = 64;
  std::size_t max_event_streams_per_ticket = 4;
  int max_time_jump_s = 600;  // a batch starting later than this after the session's last: 422
  std::string tls_cert;
  std::string tls_key;
  bool access_log = true;
};

struct ConfigResult {
  std::optional<ServeConfig> config;  // empty on error or --help
  int exit_code = 0;                  // for main when config is empty
  std::string message;                // the error or the help text
};

using EnvLookup = std::function<std::optional<std::string>(const std::string& name)>;

// Pure: parses `args` (after "serve") and the environment through `env`, validates the result
// (ports, sizes, TLS files given in pairs, keys vs. host).
ConfigResult parse_serve_config(const std::vector<std::string>& args, const EnvLookup& env);

// The web/ folder next to an installed or built binary: <exe>/../share/pedonav/web, then
// <exe>/../../web and <exe>/../../../web (a build tree), then ./web.
std::string default_web_dir(const std::string& executable_path);

bool is_loopback_host(const std::string& host);

}  // namespace pedonav::server
