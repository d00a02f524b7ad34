#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "formats/sensorlogger_push.h"
#include "service/session_service.h"
#include "storage/store.h"

namespace pedonav::service {

// A push token as its owner sees it; the secret is shown once, at creation.
struct PushToken {
  std::string id;
  std::string app;  // "sensorlogger"
  std::string label;
  std::int64_t created_at_ms = 0;
  std::optional<std::int64_t> revoked_at_ms;
};

struct CreatedPushToken {
  PushToken token;
  std::string secret;  // 64 hex digits; only its SHA-256 is stored
};

// A push the phone app must show its user: an unknown or revoked token, a message it cannot
// use, a recording whose session has ended. The HTTP layer answers it as Sensor Logger expects.
class PushRefused : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct PushAck {
  bool test = false;       // the app's "Tap to test pushing": nothing stored
  std::string session_id;  // public id of the pedonav session ("sl-<the app's sessionId>")
  bool created = false;    // this message started the session
  IngestAck ack;
  std::vector<std::string> notes;  // the message's unit and sign decisions
};

// Live data from phone apps that push over HTTP without an Authorization header (Sensor Logger):
// the secret is a push token in the URL, created and revoked by an API key's owner, stored hashed.
// Each of the app's recordings (its sessionId) becomes one pedonav session of the token's owner,
// created on its first message with the app's deviceId; each message is a batch whose seq is the
// app's messageId, so a message sent twice is stored once and one that arrives late is put in
// its place. The session is the recording's from then on: settings patched meanwhile stay.
//
// A device sends one recording at a time. When it sends one that started later than its current
// one by the app's own sample times (not by arrival: a late message of the recording before must
// not end this one), the current one ends. A recording also ends after idle_timeout without a
// message (end_idle_sessions, called periodically), timed by a monotonic clock. The store keeps
// each device's current recording, so recordings left open by a restart end by the same rule.
class PushService {
 public:
  // now_ms: the wall clock, for the times stored; idle_clock_ms: a monotonic clock, for the idle
  // timeout (a wall clock stepped forward ended every open recording at once).
  PushService(storage::Store& store, SessionService& sessions, std::function<std::int64_t()> now_ms,
              std::chrono::milliseconds idle_timeout,
              std::function<std::int64_t()> idle_clock_ms = SessionService::steady_clock_ms);

  // body: {"app": "sensorlogger", "label": "..."} (label optional, at most 256 characters).
  CreatedPushToken create_token(const std::string& owner, const nlohmann::json& body);
  std::vector<PushToken> list_tokens(const std::string& owner);
  void revoke_token(const std::string& owner, const std::string& id);  // not_found

  // One Sensor Logger message pushed to the URL of `token`. Throws PushRefused.
  PushAck push_sensorlogger(std::string_view token, std::string_view body,
                            formats::PushPlatform platform);

  // Ends every push session without a message for the idle timeout; returns how many.
  std::size_t end_idle_sessions();

 private:
  struct Recording {
    std::string owner;
    std::string session_id;
    std::optional<std::int64_t> first_t_ns;  // the earliest sample time of its messages
    std::int64_t last_message_ms = 0;        // idle_clock_ms_ at its latest message
  };
  // One token's one device. `mutex` serialises its messages with its idle end: a message is
  // taken before the end (which then waits for the next silence) or refused after it, never
  // acknowledged and then its recording ended for the silence before it.
  struct Device {
    std::mutex mutex;
    std::optional<Recording> current;
    bool removed = false;  // taken out of devices_ once its recording ended: take a new entry
  };

  std::shared_ptr<Device> device_entry(const std::string& key);
  // The device's recording `session_id`, created (if may_create) unless it exists; whether it
  // was created. Throws ServiceError.
  bool open_session(const std::string& owner, const std::string& session_id,
                    const std::string& device_id, const std::string& app_session_id,
                    bool may_create);
  // After a message of `session_id`, not older than the current recording, was taken: it becomes
  // (or stays) the device's current recording, and the one before ends.
  void note_message(Device& device, const std::string& token_id, const std::string& device_id,
                    const std::string& owner, const std::string& session_id,
                    std::optional<std::int64_t> first_t_ns);

  storage::Store& store_;
  SessionService& sessions_;
  std::function<std::int64_t()> now_ms_;
  std::chrono::milliseconds idle_timeout_;
  std::function<std::int64_t()> idle_clock_ms_;
  std::mutex mutex_;                                        // guards devices_
  std::map<std::string, std::shared_ptr<Device>> devices_;  // by token id '\n' device id
};

}  // namespace pedonav::service
