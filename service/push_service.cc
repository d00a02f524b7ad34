#include "service/push_service.h"

#include <array>
#include <cstdio>

#include "formats/field_error.h"
#include "service/secrets.h"
#include "service/service_error.h"

namespace pedonav::service {
namespace {

PushToken public_token(const storage::PushTokenRecord& record) {
  return {record.id, record.app, record.label, record.created_at_ms, record.revoked_at_ms};
}

// The app's ids as pedonav ids: characters outside the allowed ones become '_', cut to length.
std::string sanitized(const std::string& text, std::size_t max_size, bool allow_dot_colon) {
  std::string out;
  for (const char c : text.substr(0, max_size)) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_' || (allow_dot_colon && (c == '.' || c == ':'));
    out += ok ? c : '_';
  }
  return out;
}

nlohmann::json batch_body(std::int64_t seq, const std::vector<core::Sample>& samples) {
  nlohmann::json body = {{"seq", seq}};
  for (const core::Sample& s : samples) {
    body[std::string(core::sensor_name(s.sensor))].push_back(
        {s.t_ns, s.value.x(), s.value.y(), s.value.z()});
  }
  return body;
}

}  // namespace

PushService::PushService(storage::Store& store, SessionService& sessions,
                         std::function<std::int64_t()> now_ms,
                         std::chrono::milliseconds idle_timeout)
    : store_(store), sessions_(sessions), now_ms_(std::move(now_ms)), idle_timeout_(idle_timeout) {}

CreatedPushToken PushService::create_token(const std::string& owner, const nlohmann::json& body) {
  if (!body.is_object()) throw formats::FieldError("", "expected an object {app, label}");
  for (const auto& [key, value] : body.items()) {
    if (key != "app" && key != "label") {
      throw formats::FieldError("/" + key, "unknown field; expected app, label");
    }
  }
  if (!body.contains("app") || body["app"] != "sensorlogger") {
    throw formats::FieldError("/app", "required; expected \"sensorlogger\"");
  }
  std::string label;
  if (body.contains("label")) {
    if (!body["label"].is_string() || body["label"].get<std::string>().size() > 256) {
      throw formats::FieldError("/label", "expected a string of at most 256 characters");
    }
    label = body["label"].get<std::string>();
  }
  CreatedPushToken created;
  created.secret = random_hex(32);
  const storage::PushTokenRecord record{.id = "pt_" + random_hex(8),
                                        .owner = owner,
                                        .app = "sensorlogger",
                                        .label = label,
                                        .token_sha256 = sha256_hex(created.secret),
                                        .created_at_ms = now_ms_(),
                                        .revoked_at_ms = std::nullopt};
  if (!store_.create_push_token(record)) throw unavailable("token collision; try again");
  created.token = public_token(record);
  return created;
}

std::vector<PushToken> PushService::list_tokens(const std::string& owner) {
  std::vector<PushToken> tokens;
  for (const storage::PushTokenRecord& record : store_.list_push_tokens(owner)) {
    tokens.push_back(public_token(record));
  }
  return tokens;
}

void PushService::revoke_token(const std::string& owner, const std::string& id) {
  if (!store_.revoke_push_token(owner, id, now_ms_())) {
    throw not_found("no push token " + id + " (or it is revoked already)");
  }
}

PushAck PushService::push_sensorlogger(std::string_view token, std::string_view body,
                                       formats::PushPlatform platform) {
  const std::optional<storage::PushTokenRecord> record = store_.find_push_token(sha256_hex(token));
  if (!record || record->revoked_at_ms || record->app != "sensorlogger") {
    throw PushRefused(
        "pedonav: this push URL's token is unknown or revoked. Create a token (POST "
        "/v1/push-tokens) and paste its push URL into Sensor Logger.");
  }
  formats::SensorLoggerMessage message;
  try {
    message = formats::parse_sensorlogger_message(body, platform);
  } catch (const formats::FieldError& error) {
    throw PushRefused("pedonav: message not used: " + error.pointer() + ": " + error.reason());
  }
  PushAck push;
  push.test = message.test;
  if (message.test) return push;
  push.notes = message.notes;
  push.session_id = "sl-" + sanitized(message.session_id, 61, false);
  const std::string device_id = sanitized(message.device_id, 128, true);
  const std::string& owner = record->owner;
  try {
    push.created =
        sessions_
            .create_session(owner,
                            {{"device_id", device_id},
                             {"name", "Sensor Logger " + message.session_id.substr(0, 64)}},
                            push.session_id)
            .created;
    push.ack = sessions_.ingest_batch(owner, push.session_id,
                                      batch_body(message.message_id, message.samples).dump());
    // Only a message the session took marks the device's current recording: a late one into a
    // session that has ended must not end the one that followed it.
    track(record->id + "\n" + device_id, owner, push.session_id);
  } catch (const ServiceError& error) {
    if (error.kind() == ServiceError::Kind::kUnavailable) throw;
    throw PushRefused("pedonav: recording " + push.session_id + ": " + error.what() +
                      (error.kind() == ServiceError::Kind::kConflict
                           ? " (a new recording in Sensor Logger starts a new session)"
                           : ""));
  } catch (const formats::FieldError& error) {
    throw PushRefused("pedonav: message " + std::to_string(message.message_id) + ": " +
                      error.pointer() + ": " + error.reason());
  }
  return push;
}

void PushService::track(const std::string& key, const std::string& owner,
                        const std::string& session_id) {
  std::optional<OpenRecording> previous;
  {
    const std::lock_guard lock(mutex_);
    OpenRecording& open = open_[key];
    if (!open.session_id.empty() && open.session_id != session_id) previous = open;
    open = {owner, session_id, now_ms_()};
  }
  // The device started another recording: the one before has stopped.
  if (previous) {
    try {
      sessions_.end_session(previous->owner, previous->session_id);
    } catch (const ServiceError&) {
      // deleted or ended meanwhile
    }
  }
}

std::size_t PushService::end_idle_sessions() {
  std::vector<OpenRecording> idle;
  {
    const std::lock_guard lock(mutex_);
    const std::int64_t now = now_ms_();
    for (auto it = open_.begin(); it != open_.end();) {
      if (now - it->second.last_message_ms >= idle_timeout_.count()) {
        idle.push_back(it->second);
        it = open_.erase(it);
      } else {
        ++it;
      }
    }
  }
  std::size_t ended = 0;
  for (const OpenRecording& recording : idle) {
    try {
      sessions_.end_session(recording.owner, recording.session_id);
      ++ended;
    } catch (const ServiceError&) {
      // deleted or ended meanwhile
    }
  }
  return ended;
}

}  // namespace pedonav::service
