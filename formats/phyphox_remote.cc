#include "formats/phyphox_remote.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <string_view>

#include "formats/field_error.h"
#include "formats/text_fields.h"

namespace pedonav::formats {
namespace {

using nlohmann::json;

// obj[key] when it is a string, else "".
std::string string_field(const json& obj, const char* key) {
  const auto it = obj.find(key);
  return it != obj.end() && it->is_string() ? it->get<std::string>() : std::string();
}

bool contains_lower(std::string_view text, std::string_view word) {
  std::string lower(text);
  std::transform(lower.begin(), lower.end(), lower.begin(), to_lower);
  return lower.find(word) != std::string::npos;
}

// One entry of /config's "inputs": {"source": "accelerometer", "outputs": [{"x": "accX"}, …]}.
std::optional<PhyphoxBuffers> input_buffers(const json& input) {
  const auto outputs = input.find("outputs");
  if (outputs == input.end() || !outputs->is_array()) return std::nullopt;
  PhyphoxBuffers buffers;
  for (const json& output : *outputs) {
    if (!output.is_object()) continue;
    for (const auto& [component, name] : output.items()) {
      if (!name.is_string()) continue;
      if (component == "x") buffers.x = name.get<std::string>();
      if (component == "y") buffers.y = name.get<std::string>();
      if (component == "z") buffers.z = name.get<std::string>();
      if (component == "t") buffers.t = name.get<std::string>();
    }
  }
  if (buffers.x.empty() || buffers.y.empty() || buffers.z.empty() || buffers.t.empty()) {
    return std::nullopt;
  }
  return buffers;
}

std::optional<PhyphoxBuffers> from_inputs(const json& config, std::string_view source) {
  const auto inputs = config.find("inputs");
  if (inputs == config.end() || !inputs->is_array()) return std::nullopt;
  for (const json& input : *inputs) {
    if (input.is_object() && string_field(input, "source") == source) return input_buffers(input);
  }
  return std::nullopt;
}

// The buffers named <prefix>X, <prefix>Y, <prefix>Z and <prefix>_time, as phyphox's own
// experiments name them.
std::optional<PhyphoxBuffers> from_names(const std::set<std::string>& names,
                                         std::initializer_list<std::string_view> prefixes) {
  for (const std::string_view prefix : prefixes) {
    const std::string p(prefix);
    PhyphoxBuffers buffers{p + "X", p + "Y", p + "Z", p + "_time"};
    if (names.contains(buffers.x) && names.contains(buffers.y) && names.contains(buffers.z) &&
        names.contains(buffers.t)) {
      return buffers;
    }
  }
  return std::nullopt;
}

std::set<std::string> buffer_names(const json& config) {
  std::set<std::string> names;
  const auto buffers = config.find("buffers");
  if (buffers == config.end() || !buffers->is_array()) {
    throw FieldError("/buffers", "expected the experiment's list of buffers (phyphox /config)");
  }
  for (const json& buffer : *buffers) {
    if (buffer.is_object() && buffer.contains("name") && buffer["name"].is_string()) {
      names.insert(buffer["name"].get<std::string>());
    }
  }
  return names;
}

std::string after_text(const std::optional<double>& after_s) {
  return after_s ? format_significant(*after_s, 17) : std::string("full");
}

const json& column(const json& answer, const std::string& name) {
  const auto buffer = answer.find("buffer");
  if (buffer == answer.end() || !buffer->is_object()) {
    throw FieldError("/buffer", "expected the buffers asked for (phyphox /get)");
  }
  const auto entry = buffer->find(name);
  if (entry == buffer->end() || !entry->is_object() || !entry->contains("buffer") ||
      !(*entry)["buffer"].is_array()) {
    throw FieldError("/buffer/" + name + "/buffer", "expected the buffer's values");
  }
  return (*entry)["buffer"];
}

// One cell: a number, or null (phyphox's NaN). Anything else is not phyphox's answer.
std::optional<double> cell(const json& values, std::size_t i, const std::string& name) {
  const json& value = values[i];
  if (value.is_null()) return std::nullopt;
  if (!value.is_number()) {
    throw FieldError("/buffer/" + name + "/buffer/" + std::to_string(i),
                     "expected a number or null");
  }
  const double number = value.get<double>();
  return std::isfinite(number) ? std::optional<double>(number) : std::nullopt;
}

// The samples of one sensor after `after_s`; advances `last_s` to the last time read.
void read_sensor(const json& answer, const PhyphoxBuffers& buffers, core::Sensor sensor,
                 const std::optional<double>& after_s, std::vector<core::Sample>& samples,
                 std::optional<double>& last_s, std::uint64_t& skipped) {
  const json& t = column(answer, buffers.t);
  const std::array<const json*, 3> axes = {&column(answer, buffers.x), &column(answer, buffers.y),
                                           &column(answer, buffers.z)};
  const std::array<const std::string*, 3> names = {&buffers.x, &buffers.y, &buffers.z};
  std::size_t rows = t.size();
  for (const json* axis : axes) rows = std::min(rows, axis->size());
  last_s = after_s;
  std::int64_t previous_t_ns = 0;
  bool any = false;
  for (std::size_t i = 0; i < rows; ++i) {
    const std::optional<double> t_s = cell(t, i, buffers.t);
    if (!t_s) {  // padding
      ++skipped;
      continue;
    }
    if (last_s && *t_s <= *last_s) continue;  // already read: the threshold may be inclusive
    last_s = *t_s;
    core::Sample sample{.t_ns = std::llround(*t_s * core::kNsPerS), .sensor = sensor};
    bool complete = core::is_valid_timestamp(sample.t_ns) && !(any && sample.t_ns <= previous_t_ns);
    for (std::size_t axis = 0; axis < 3 && complete; ++axis) {
      const std::optional<double> value = cell(*axes[axis], i, *names[axis]);
      complete = value.has_value();
      if (value) sample.value[static_cast<Eigen::Index>(axis)] = *value;
    }
    if (!complete) {
      ++skipped;
      continue;
    }
    samples.push_back(sample);
    previous_t_ns = sample.t_ns;
    any = true;
  }
}

}  // namespace

std::optional<PhyphoxBuffers> parse_phyphox_buffers(const std::string& list) {
  std::vector<std::string_view> fields;
  split(trim(list), ',', fields);
  if (fields.size() != 4) return std::nullopt;
  for (const std::string_view field : fields) {
    if (field.empty()) return std::nullopt;
  }
  return PhyphoxBuffers{std::string(fields[0]), std::string(fields[1]), std::string(fields[2]),
                        std::string(fields[3])};
}

PhyphoxChannels phyphox_channels(const json& config,
                                 const std::optional<PhyphoxBuffers>& accelerometer,
                                 const std::optional<PhyphoxBuffers>& gyroscope) {
  if (!config.is_object()) throw FieldError("", "expected phyphox's /config object");
  PhyphoxChannels channels;
  channels.title = string_field(config, "title");
  const std::set<std::string> names = buffer_names(config);
  const auto check = [&](const PhyphoxBuffers& buffers, const char* what) {
    for (const std::string* name : {&buffers.x, &buffers.y, &buffers.z, &buffers.t}) {
      if (!names.contains(*name)) {
        throw FieldError("/buffers", std::string("the experiment has no buffer '") + *name +
                                         "' for the " + what);
      }
    }
    return buffers;
  };

  const bool titled_linear = contains_lower(channels.title, "without g") ||
                             contains_lower(channels.title, "linear acceleration");
  if (accelerometer) {
    channels.accelerometer = check(*accelerometer, "accelerometer");
    channels.linear = titled_linear;
  } else if (std::optional<PhyphoxBuffers> found = from_inputs(config, "accelerometer")) {
    channels.accelerometer = check(*found, "accelerometer");
    channels.linear = titled_linear;
  } else if (std::optional<PhyphoxBuffers> linear = from_inputs(config, "linear_acceleration")) {
    channels.accelerometer = check(*linear, "linear acceleration");
    channels.linear = true;
  } else if (std::optional<PhyphoxBuffers> named = from_names(names, {"acc"})) {
    channels.accelerometer = *named;
    channels.linear = titled_linear;
  } else if (std::optional<PhyphoxBuffers> lin = from_names(names, {"lin"})) {
    channels.accelerometer = *lin;
    channels.linear = true;
  } else {
    throw FieldError("/buffers",
                     "no accelerometer: expected an input 'accelerometer' or "
                     "'linear_acceleration', or the buffers accX, accY, accZ, acc_time (pass "
                     "--accelerometer-buffers for a custom experiment)");
  }

  if (gyroscope) {
    channels.gyroscope = check(*gyroscope, "gyroscope");
  } else if (std::optional<PhyphoxBuffers> found = from_inputs(config, "gyroscope")) {
    channels.gyroscope = check(*found, "gyroscope");
  } else {
    channels.gyroscope = from_names(names, {"gyr", "gyro"});
  }
  return channels;
}

std::string phyphox_get_target(const PhyphoxChannels& channels, const PhyphoxCursor& cursor) {
  std::string target = "/get?";
  const auto add = [&](const PhyphoxBuffers& buffers, const std::optional<double>& after_s) {
    const std::string after = after_text(after_s);
    for (const std::string* axis : {&buffers.x, &buffers.y, &buffers.z}) {
      target += *axis + "=" + after + "%7C" + buffers.t + "&";
    }
    target += buffers.t + "=" + after;
  };
  add(channels.accelerometer, cursor.accelerometer_after_s);
  if (channels.gyroscope) {
    target += "&";
    add(*channels.gyroscope, cursor.gyroscope_after_s);
  }
  return target;
}

PhyphoxReading read_phyphox_get(const json& answer, const PhyphoxChannels& channels,
                                const PhyphoxCursor& cursor) {
  if (!answer.is_object()) throw FieldError("", "expected phyphox's /get object");
  PhyphoxReading reading;
  read_sensor(answer, channels.accelerometer, core::Sensor::kAccelerometer,
              cursor.accelerometer_after_s, reading.accelerometer,
              reading.next.accelerometer_after_s, reading.skipped);
  if (channels.gyroscope) {
    read_sensor(answer, *channels.gyroscope, core::Sensor::kGyroscope, cursor.gyroscope_after_s,
                reading.gyroscope, reading.next.gyroscope_after_s, reading.skipped);
  }
  const auto status = answer.find("status");
  if (status != answer.end() && status->is_object()) {
    const auto measuring = status->find("measuring");
    reading.measuring =
        measuring != status->end() && measuring->is_boolean() && measuring->get<bool>();
    reading.session = string_field(*status, "session");
  }
  return reading;
}

}  // namespace pedonav::formats
