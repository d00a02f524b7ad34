#include "service/push_service.h"

#include <algorithm>

#include "formats/field_error.h"
#include "service/secrets.h"
#include "service/service_error.h"

namespace pedonav::service {
namespace {

PushToken public_token(const storage::PushTokenRecord& record) {
  return {record.id, record.app, record.label, record.created_at_ms, record.revoked_at_ms};
}

// The app's ids as pedonav ids of at most max_size characters: as they are when short enough
// and of allowed characters only; else a readable start (other characters as '_'), '-' and 16 hex
// digits of the whole id's SHA-256, so that ids sharing a start or differing only in characters
// replaced stay apart.
std::string app_id(const std::string& text, std::size_t max_size, bool allow_dot_colon) {
  constexpr std::size_t kHashDigits = 16;
  std::string out;
  for (const char c : text) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_' || (allow_dot_colon && (c == '.' || c == ':'));
    out += ok ? c : '_';
  }
  if (out == text && !out.empty() && out.size() <= max_size) return out;
  out.resize(std::min(out.size(), max_size - kHashDigits - 1));
  return out + "-" + sha256_hex(text).substr(0, kHashDigits);
}

// At most max_bytes of UTF-8 text, never ending inside a character.
std::string utf8_prefix(const std::string& text, std::size_t max_bytes) {
  if (text.size() <= max_bytes) return text;
  std::size_t size = max_bytes;
  while (size > 0 && (static_cast<unsigned char>(text[size]) & 0xC0u) == 0x80u) --size;
  return text.substr(0, size);
}

std::optional<std::int64_t> first_t_ns(const std::vector<core::Sample>& samples) {
  if (samples.empty()) return std::nullopt;
  return std::min_element(samples.begin(), samples.end(),
                          [](const auto& a, const auto& b) { return a.t_ns < b.t_ns; })
      ->t_ns;
}

std::string device_key(const std::string& token_id, const std::string& device_id) {
  return token_id + "\n" + device_id;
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
                         std::chrono::milliseconds idle_timeout,
                         std::function<std::int64_t()> idle_clock_ms)
    : store_(store),
      sessions_(sessions),
      now_ms_(std::move(now_ms)),
      idle_timeout_(idle_timeout),
      idle_clock_ms_(std::move(idle_clock_ms)) {
  // Recordings open when the server stopped: silent since it started, unless a message comes.
  const std::int64_t now = idle_clock_ms_();
  for (const storage::PushRecordingRecord& open : store_.list_push_recordings()) {
    auto device = std::make_shared<Device>();
    device->current = Recording{open.owner, open.session_id, open.first_t_ns, now};
    devices_[device_key(open.token_id, open.device_id)] = std::move(device);
  }
}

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
  push.session_id = "sl-" + app_id(message.session_id, 61, false);
  const std::string device_id = app_id(message.device_id, 128, true);
  const std::string& owner = record->owner;
  const std::string key = device_key(record->id, device_id);
  std::shared_ptr<Device> device = device_entry(key);
  std::unique_lock lock(device->mutex);
  while (device->removed) {
    lock.unlock();
    device = device_entry(key);
    lock = std::unique_lock(device->mutex);
  }
  const std::optional<std::int64_t> message_t_ns = first_t_ns(message.samples);
  const Recording* current = device->current ? &*device->current : nullptr;
  const bool is_current = current && current->session_id == push.session_id;
  // Recordings of one device do not overlap in time: one whose samples start before the current
  // one's is older, and a late message of it leaves the current one open.
  const bool is_older = !is_current && current && current->first_t_ns &&
                        (!message_t_ns || *message_t_ns < *current->first_t_ns);
  try {
    // The current recording's session exists: it is not created again (a PATCH of its settings
    // stays), only fed. An older one's is fed only if it exists.
    if (!is_current) {
      push.created = open_session(owner, push.session_id, device_id, message.session_id, !is_older);
    }
    push.ack = sessions_.ingest_batch(
        owner, push.session_id, batch_body(message.message_id, message.samples).dump(),
        formats::BatchEncoding::kJson, SessionService::TimeJumps::kAccept);
  } catch (const ServiceError& error) {
    if (error.kind() == ServiceError::Kind::kUnavailable) throw;
    if (is_older && error.kind() == ServiceError::Kind::kNotFound) {
      throw PushRefused("pedonav: recording " + push.session_id + ": not used, " +
                        (message_t_ns ? "its readings are older than those of "
                                      : "a message without readings, while this device sends ") +
                        current->session_id);
    }
    throw PushRefused("pedonav: recording " + push.session_id + ": " + error.what() +
                      (error.kind() == ServiceError::Kind::kConflict
                           ? " (a new recording in Sensor Logger starts a new session)"
                           : ""));
  } catch (const formats::FieldError& error) {
    throw PushRefused("pedonav: message " + std::to_string(message.message_id) + ": " +
                      error.pointer() + ": " + error.reason());
  }
  if (!is_older) note_message(*device, record->id, device_id, owner, push.session_id, message_t_ns);
  return push;
}

std::shared_ptr<PushService::Device> PushService::device_entry(const std::string& key) {
  const std::lock_guard lock(mutex_);
  std::shared_ptr<Device>& slot = devices_[key];
  if (!slot) slot = std::make_shared<Device>();
  return slot;
}

bool PushService::open_session(const std::string& owner, const std::string& session_id,
                               const std::string& device_id, const std::string& app_session_id,
                               bool may_create) {
  try {
    const SessionInfo existing = sessions_.get_session(owner, session_id);
    if (existing.device_id != device_id) {
      throw conflict("session " + session_id + " belongs to another device");
    }
    return false;
  } catch (const ServiceError& error) {
    if (error.kind() != ServiceError::Kind::kNotFound || !may_create) throw;
  }
  return sessions_
      .create_session(
          owner,
          {{"device_id", device_id}, {"name", "Sensor Logger " + utf8_prefix(app_session_id, 64)}},
          session_id)
      .created;
}

void PushService::note_message(Device& device, const std::string& token_id,
                               const std::string& device_id, const std::string& owner,
                               const std::string& session_id,
                               std::optional<std::int64_t> first_t_ns) {
  const std::int64_t now = idle_clock_ms_();
  if (device.current && device.current->session_id == session_id) {
    Recording& current = device.current.value();
    if (first_t_ns && (!current.first_t_ns || *first_t_ns < *current.first_t_ns)) {
      store_.put_push_recording({token_id, device_id, owner, session_id, first_t_ns});
      current.first_t_ns = first_t_ns;
    }
    current.last_message_ms = now;
    return;
  }
  // Stored first: when that fails, the device goes on with the recording it had.
  store_.put_push_recording({token_id, device_id, owner, session_id, first_t_ns});
  std::optional<Recording> previous = std::move(device.current);
  device.current = Recording{owner, session_id, first_t_ns, now};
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
  std::vector<std::pair<std::string, std::shared_ptr<Device>>> devices;
  {
    const std::lock_guard lock(mutex_);
    devices.assign(devices_.begin(), devices_.end());
  }
  std::size_t ended = 0;
  for (const auto& [key, device] : devices) {
    const std::lock_guard lock(device->mutex);
    if (device->removed) continue;
    if (device->current &&
        idle_clock_ms_() - device->current->last_message_ms < idle_timeout_.count()) {
      continue;
    }
    if (device->current) {
      const Recording& idle = *device->current;
      try {
        sessions_.end_session(idle.owner, idle.session_id);
        ++ended;
      } catch (const ServiceError&) {
        // deleted or ended meanwhile
      } catch (const storage::StoreError&) {
        continue;  // still open: the next pass tries again
      }
      try {
        const std::size_t split = key.find('\n');
        store_.delete_push_recording(key.substr(0, split), key.substr(split + 1), idle.session_id);
      } catch (const storage::StoreError&) {
        // Left in the store: after a restart the recording is found ended, and removed then.
      }
    }
    device->removed = true;
    const std::lock_guard devices_lock(mutex_);
    if (const auto it = devices_.find(key); it != devices_.end() && it->second == device) {
      devices_.erase(it);
    }
  }
  return ended;
}

}  // namespace pedonav::service
