#include "server/serve_command.h"

#include <malloc.h>
#include <pthread.h>
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <thread>

#include "api/api_keys.h"
#include "api/metrics.h"
#include "api/router.h"
#include "api/routes.h"
#include "server/database_lock.h"
#include "server/http_server.h"
#include "service/push_service.h"
#include "service/session_service.h"
#include "storage/open_store.h"
#include "storage/store.h"

namespace pedonav::server {
namespace {

std::optional<api::ApiKeys> load_keys(const ServeConfig& config, std::string& error) {
  std::string text = config.api_keys;
  if (!config.api_keys_file.empty()) {
    std::ifstream file(config.api_keys_file);
    if (!file) {
      error = "cannot read --api-keys-file " + config.api_keys_file;
      return std::nullopt;
    }
    std::stringstream content;
    content << '\n' << file.rdbuf();
    text += content.str();
  }
  try {
    return api::ApiKeys::parse(text);
  } catch (const std::invalid_argument& e) {
    error = e.what();
    return std::nullopt;
  }
}

std::int64_t unix_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Keys loaded, or none on a loopback address (or when insecure remote access is asked for);
// otherwise the message for stderr.
std::optional<api::ApiKeys> keys_for(const ServeConfig& config, std::string& error) {
  std::optional<api::ApiKeys> keys = load_keys(config, error);
  if (keys && keys->empty() && !is_loopback_host(config.host) && !config.allow_insecure_remote) {
    error = "refusing to listen on " + config.host +
            " without API keys; configure --api-keys-file (or PEDONAV_API_KEYS), or pass "
            "--allow-insecure-remote";
    return std::nullopt;
  }
  return keys;
}

// The TLS files given can be read and are not empty; otherwise the message for stderr.
bool tls_files_readable(const ServeConfig& config, std::string& error) {
  for (const auto& [flag, path] :
       {std::pair{"--tls-cert", config.tls_cert}, std::pair{"--tls-key", config.tls_key}}) {
    if (path.empty()) continue;
    if (std::ifstream file(path); !file || file.peek() == std::ifstream::traits_type::eof()) {
      error = std::string("cannot read ") + flag + " " + path + ": " +
              (file ? "the file is empty" : std::strerror(errno));
      return false;
    }
  }
  return true;
}

// Each connection is a file descriptor: the soft limit (often 1,024) is raised to the hard one.
// Returns how many connections fit, leaving room for the database, its WAL and the web files.
std::size_t raise_descriptor_limit() {
  constexpr rlim_t kReserved = 128;
  rlimit files{};
  if (getrlimit(RLIMIT_NOFILE, &files) != 0) return 1;
  files.rlim_cur = files.rlim_max;
  setrlimit(RLIMIT_NOFILE, &files);
  getrlimit(RLIMIT_NOFILE, &files);
  if (files.rlim_cur == RLIM_INFINITY) return std::numeric_limits<std::size_t>::max();
  return files.rlim_cur > kReserved ? static_cast<std::size_t>(files.rlim_cur - kReserved) : 1;
}

// Signals go to one thread that stops the server. Every other thread, including those the store
// and the server start later, inherits this mask and never sees them.
sigset_t block_stop_signals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  return signals;
}

// The database file, locked against a second server on it (none for an in-memory one or a
// PostgreSQL URI, which replicas share), and its store; nullopt with `error` set when either fails.
struct Database {
  std::optional<DatabaseLock> lock;
  std::unique_ptr<storage::Store> store;
};

std::optional<Database> open_database(const std::string& db, std::string& error) {
  const bool unlocked = db.empty() || db == ":memory:" || storage::is_postgres_uri(db);
  Database database{unlocked ? std::nullopt : DatabaseLock::acquire(db, error), nullptr};
  if (!unlocked && !database.lock) return std::nullopt;
  try {
    database.store = storage::open_store(db);
  } catch (const storage::StoreError& e) {
    error = e.what();
    return std::nullopt;
  }
  return database;
}

// Serves until SIGINT or SIGTERM (blocked in `signals`, taken by a thread of its own); meanwhile
// push sessions end when their recording has been silent for --push-idle-s. False when listening
// failed.
bool serve_until_signalled(HttpServer& server, service::SessionService& sessions,
                           service::PushService& push, const sigset_t& signals) {
  std::atomic<bool> stopping = false;
  std::thread stopper([&] {
    int signal = 0;
    sigwait(&signals, &signal);
    stopping = true;
    std::fprintf(stderr, "pedonav serve: stopping (signal %d)\n", signal);
    sessions.shutdown();
    server.stop();
  });
  std::thread idle_ender([&] {
    while (!stopping && !sessions.is_shutting_down()) {
      push.end_idle_sessions();
      malloc_trim(0);  // the arenas' free pages back to the system (see mallopt in run_serve)
      for (int i = 0; i < 10 && !stopping; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    }
  });
  const bool served = server.listen();
  if (!stopping) pthread_kill(stopper.native_handle(), SIGTERM);  // release the waiting thread
  stopper.join();
  stopping = true;
  idle_ender.join();
  return served;
}

}  // namespace

int run_serve(const std::vector<std::string>& args, const EnvLookup& env,
              const std::string& executable_path) {
  ConfigResult parsed = parse_serve_config(args, env);
  if (!parsed.config) {
    std::fprintf(parsed.exit_code == 0 ? stdout : stderr, "%s\n", parsed.message.c_str());
    return parsed.exit_code;
  }
  ServeConfig& config = *parsed.config;
  if (config.web.empty()) config.web = default_web_dir(executable_path);

  std::string error;
  const std::optional<api::ApiKeys> keys = keys_for(config, error);
  if (!keys || !tls_files_readable(config, error)) {
    std::fprintf(stderr, "pedonav serve: %s\n", error.c_str());
    return 2;
  }

  // A block above 2 MiB (a /track page of 10,000 points, an upload) is a mapping of its own,
  // returned to the system when freed. glibc's default threshold rises to the largest block freed
  // (up to 32 MiB), after which multi-megabyte bodies come from the arenas and stay resident: 60
  // clients that never read a 3 MB /track page left the server at 537 MB after they had gone.
  // Below it (a trajectory page is at most ~1.8 MB) the arenas' memory is reused, and up to 8 MiB
  // free at the top of an arena is kept: a fresh mapping per response cost a page fault per 4 KiB,
  // 12.5 → 5.2 ms p50 for the trajectory of a 1-hour session (docs/reliability.md, Memory). The
  // serve loop returns the arenas' free pages once a second (malloc_trim).
  mallopt(M_MMAP_THRESHOLD, 2 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 8 * 1024 * 1024);
  config.max_connections = std::min(config.max_connections, raise_descriptor_limit());

  const sigset_t signals = block_stop_signals();

  std::optional<Database> database = open_database(config.db, error);
  if (!database) {
    std::fprintf(stderr, "pedonav serve: %s\n", error.c_str());
    return 1;
  }
  storage::Store& store = *database->store;

  service::SessionService sessions(
      store,
      {.max_samples_per_batch = config.max_samples_per_batch,
       .max_sessions_per_owner = config.max_sessions_per_key,
       .upload_batch_samples = 1000,
       .unload_idle_ms = std::int64_t{config.unload_idle_s} * 1000,
       .resident_steps = config.resident_steps,
       .max_time_jump_ns = std::int64_t{config.max_time_jump_s} * 1'000'000'000},
      unix_ms);
  service::PushService push(store, sessions, unix_ms, std::chrono::seconds(config.push_idle_s));
  api::Metrics metrics;
  api::Router router;
  api::mount_routes(router, {sessions, push, metrics, *keys, [&store] { return store.ping(); }},
                    std::make_shared<api::ReadTickets>(), event_stream_settings(config));
  HttpServer server(config, router, metrics);
  if (!server.valid()) {
    std::fprintf(stderr,
                 "pedonav serve: cannot use --tls-cert %s with --tls-key %s: expected a PEM "
                 "certificate (chain) and the PEM private key that matches it\n",
                 config.tls_cert.c_str(), config.tls_key.c_str());
    return 1;
  }
  const int port = server.bind(config.host, config.port);
  if (port < 0) {
    std::fprintf(stderr,
                 "pedonav serve: cannot listen on %s:%d (is another process using the port?)\n",
                 config.host.c_str(), config.port);
    return 1;
  }
  std::fprintf(stderr, "pedonav serve: listening on %s://%s:%d (db %s, web %s, %zu API keys)\n",
               config.tls_cert.empty() ? "http" : "https", config.host.c_str(), port,
               storage::describe_db(config.db).c_str(), config.web.c_str(), keys->size());

  const bool served = serve_until_signalled(server, sessions, push, signals);
  std::fprintf(stderr, "pedonav serve: stopped\n");
  return served ? 0 : 1;
}

}  // namespace pedonav::server
