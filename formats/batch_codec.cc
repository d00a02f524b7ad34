#include "formats/batch_codec.h"

#include <bit>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "formats/field_error.h"
#include "formats/utf8.h"

namespace pedonav::formats {
namespace {

static_assert(std::endian::native == std::endian::little, "the batch payload is little endian");
constexpr std::size_t kPackedSampleBytes = 8 + 1 + 3 * 8;

// RFC 6901: '~' and '/' inside a key are written ~0 and ~1.
std::string escape_pointer_token(const std::string& key) {
  std::string escaped;
  for (const char c : key) {
    if (c == '~') {
      escaped += "~0";
    } else if (c == '/') {
      escaped += "~1";
    } else {
      escaped += c;
    }
  }
  return escaped;
}

// Appends one sample of a sensor's array to the batch: timestamps must not decrease within the
// sensor, a repeated one keeps the first sample. `has_previous`/`previous_t_ns` carry the state
// of the sensor's array; `pointer` names the sample for the error.
void accept_sample(ParsedBatch& batch, const core::Sample& sample, bool& has_previous,
                   std::int64_t& previous_t_ns, const auto& pointer) {
  if (!core::is_valid_timestamp(sample.t_ns)) {
    throw FieldError(pointer() + "/0",
                     "timestamp " + std::to_string(sample.t_ns) +
                         " is beyond ±2^62 ns (146 years from the clock's origin)");
  }
  if (has_previous && sample.t_ns < previous_t_ns) {
    throw FieldError(pointer() + "/0", "timestamp " + std::to_string(sample.t_ns) +
                                           " is earlier than the previous " +
                                           std::to_string(previous_t_ns) + " of this sensor");
  }
  if (has_previous && sample.t_ns == previous_t_ns) {
    ++batch.duplicates;
    return;
  }
  const auto index = static_cast<std::size_t>(sample.sensor);
  if (batch.counts[index] == 0) batch.first_t_ns[index] = sample.t_ns;
  ++batch.counts[index];
  batch.samples.push_back(sample);
  previous_t_ns = sample.t_ns;
  has_previous = true;
}

// SAX events of one batch document, checked as they arrive. Depth 1 is the batch object, 2 a
// sensor's array, 3 one [t_ns, x, y, z] sample.
class BatchReader : public nlohmann::json_sax<nlohmann::json> {
 public:
  BatchReader(ParsedBatch& batch, std::size_t max_samples, bool require_seq,
              std::string_view encoding_name)
      : batch_(batch),
        max_samples_(max_samples),
        require_seq_(require_seq),
        encoding_name_(encoding_name) {}

  bool null() override { return value_error("null"); }
  bool boolean(bool) override { return value_error("a boolean"); }
  bool string(string_t&) override { return value_error("a string"); }
  bool binary(binary_t&) override { return value_error("binary data"); }

  bool number_integer(number_integer_t value) override {
    if (depth_ == 1 && key_ == "seq") return set_seq(value >= 0, value);
    if (depth_ == 3 && field_ == 0) return set_time(static_cast<std::int64_t>(value));
    return set_value(static_cast<double>(value));
  }
  bool number_unsigned(number_unsigned_t value) override {
    const bool fits = value <= static_cast<number_unsigned_t>(INT64_MAX);
    if (depth_ == 1 && key_ == "seq") return set_seq(fits, static_cast<std::int64_t>(value));
    if (depth_ == 3 && field_ == 0) {
      if (!fits) throw FieldError(field_pointer(), "timestamp beyond int64 nanoseconds");
      return set_time(static_cast<std::int64_t>(value));
    }
    return set_value(static_cast<double>(value));
  }
  bool number_float(number_float_t value, const string_t&) override {
    if (depth_ == 1 && key_ == "seq") return set_seq(false, 0);
    if (depth_ == 3 && field_ == 0) {
      throw FieldError(field_pointer(), "expected an integer timestamp in ns");
    }
    return set_value(value);
  }

  bool start_object(std::size_t) override {
    if (depth_ == 0) {
      depth_ = 1;
      return true;
    }
    return value_error("an object");
  }
  bool key(string_t& key) override {
    key_ = escape_pointer_token(key);
    if (key == "seq") return true;
    if (key == "accelerometer") return select(core::Sensor::kAccelerometer);
    if (key == "gyroscope") return select(core::Sensor::kGyroscope);
    if (key == "magnetometer") return select(core::Sensor::kMagnetometer);
    throw FieldError("/" + key_, std::string("unknown field; expected ") +
                                     (require_seq_ ? "seq, " : "") +
                                     "accelerometer, gyroscope or magnetometer");
  }
  bool end_object() override {
    if (require_seq_ && !has_seq_) {
      throw FieldError("/seq", "required: the client's batch sequence number");
    }
    depth_ = 0;
    return true;
  }

  bool start_array(std::size_t) override {
    if (depth_ == 1 && key_ != "seq") {
      depth_ = 2;
      item_ = 0;
      has_previous_ = false;
      return true;
    }
    if (depth_ == 2) {
      depth_ = 3;
      field_ = 0;
      if (++total_ > max_samples_) {
        throw FieldError("/" + key_,
                         "a batch holds at most " + std::to_string(max_samples_) + " samples",
                         FieldError::Kind::kTooLarge);
      }
      return true;
    }
    if (depth_ == 0) throw FieldError("", "expected a batch object");
    return value_error("an array");
  }
  bool end_array() override {
    if (depth_ == 3) {
      if (field_ != 4) throw FieldError(item_pointer(), "expected [t_ns, x, y, z]");
      finish_sample();
      depth_ = 2;
      ++item_;
      return true;
    }
    depth_ = 1;  // a sensor's array
    return true;
  }

  bool parse_error(std::size_t, const std::string&,
                   const nlohmann::json::exception& error) override {
    throw FieldError("", malformed_json_text(error, encoding_name_), FieldError::Kind::kMalformed);
  }

 private:
  bool select(core::Sensor sensor) {
    const auto index = static_cast<std::size_t>(sensor);
    if (seen_[index]) throw FieldError("/" + key_, "appears twice");
    seen_[index] = true;
    sensor_ = sensor;
    return true;
  }

  bool set_seq(bool valid, std::int64_t value) {
    if (!valid || value > kMaxBatchSeq) {
      throw FieldError(
          "/seq", "expected an integer sequence number from 0 to " + std::to_string(kMaxBatchSeq));
    }
    batch_.seq = value;
    has_seq_ = true;
    return true;
  }

  bool set_time(std::int64_t t_ns) {
    sample_.t_ns = t_ns;
    field_ = 1;
    return true;
  }

  bool set_value(double value) {
    if (depth_ != 3) return value_error("a number");  // not inside a sample
    if (field_ == 0) throw FieldError(field_pointer(), "expected an integer timestamp in ns");
    if (field_ > 3) throw FieldError(item_pointer(), "expected [t_ns, x, y, z]");
    if (!std::isfinite(value)) throw FieldError(field_pointer(), "expected a finite number");
    sample_.value(static_cast<Eigen::Index>(field_ - 1)) = value;
    ++field_;
    return true;
  }

  // A value where it does not belong: say what was expected at that place.
  bool value_error(const char* what) {
    if (depth_ == 0) throw FieldError("", "expected a batch object");
    if (depth_ == 1) {
      if (key_ == "seq") return set_seq(false, 0);
      throw FieldError("/" + key_,
                       std::string("expected an array of [t_ns, x, y, z], not ") + what);
    }
    if (depth_ == 2) throw FieldError(item_pointer(), "expected [t_ns, x, y, z]");
    if (field_ > 3) throw FieldError(item_pointer(), "expected [t_ns, x, y, z]");
    throw FieldError(field_pointer(), field_ == 0 ? "expected an integer timestamp in ns"
                                                  : "expected a finite number");
  }

  void finish_sample() {
    sample_.sensor = sensor_;
    accept_sample(batch_, sample_, has_previous_, previous_t_ns_,
                  [this] { return item_pointer(); });
  }

  std::string item_pointer() const { return "/" + key_ + "/" + std::to_string(item_); }
  std::string field_pointer() const { return item_pointer() + "/" + std::to_string(field_); }

  ParsedBatch& batch_;
  std::size_t max_samples_;
  bool require_seq_;
  std::string_view encoding_name_;  // in the message for a malformed body
  int depth_ = 0;
  std::string key_;
  core::Sensor sensor_ = core::Sensor::kAccelerometer;
  std::array<bool, core::kSensorCount> seen_{};
  bool has_seq_ = false;
  std::size_t item_ = 0;
  std::size_t field_ = 0;
  std::size_t total_ = 0;
  core::Sample sample_;
  bool has_previous_ = false;
  std::int64_t previous_t_ns_ = 0;
};

// The common case, read without a JSON library: a batch of plain keys and [t_ns, x, y, z]
// arrays, numbers per the JSON grammar converted by std::from_chars. Anything else (escapes,
// other keys or types, non-finite values, a wrong shape) returns false and the SAX reader, which
// knows every error and its pointer, reads the body again. About five times faster than SAX.
class FastBatchScanner {
 public:
  FastBatchScanner(std::string_view body, std::size_t max_samples, bool require_seq)
      : text_(body), max_samples_(max_samples), require_seq_(require_seq) {}

  bool scan(ParsedBatch& batch) {
    if (!take('{')) return false;
    std::array<bool, core::kSensorCount> seen{};
    bool has_seq = false;
    if (!peek('}')) {
      do {
        std::string_view key;
        if (!string(key) || !take(':')) return false;
        if (key == "seq") {
          std::int64_t seq = 0;
          if (has_seq || !integer(seq) || seq < 0 || seq > kMaxBatchSeq) return false;
          batch.seq = seq;
          has_seq = true;
          continue;
        }
        core::Sensor sensor = core::Sensor::kAccelerometer;
        if (key == "gyroscope") {
          sensor = core::Sensor::kGyroscope;
        } else if (key == "magnetometer") {
          sensor = core::Sensor::kMagnetometer;
        } else if (key != "accelerometer") {
          return false;
        }
        bool& seen_sensor = seen[static_cast<std::size_t>(sensor)];
        if (seen_sensor || !samples(batch, sensor, key)) return false;
        seen_sensor = true;
      } while (take(','));
    }
    if (!take('}')) return false;
    skip_space();
    return at_ == text_.size() && (has_seq || !require_seq_);
  }

 private:
  bool samples(ParsedBatch& batch, core::Sensor sensor, std::string_view key) {
    if (!take('[')) return false;
    if (take(']')) return true;
    bool has_previous = false;
    std::int64_t previous_t_ns = 0;
    std::size_t index = 0;
    do {
      core::Sample sample{0, sensor, {}};
      double x = 0.0;
      double y = 0.0;
      double z = 0.0;
      if (++total_ > max_samples_) return false;  // the SAX reader reports the 413
      if (!take('[') || !integer(sample.t_ns) || !take(',') || !number(x) || !take(',') ||
          !number(y) || !take(',') || !number(z) || !take(']')) {
        return false;
      }
      sample.value = {x, y, z};
      accept_sample(batch, sample, has_previous, previous_t_ns,
                    [&] { return "/" + std::string(key) + "/" + std::to_string(index); });
      ++index;
    } while (take(','));
    return take(']');
  }

  void skip_space() {
    while (at_ < text_.size() &&
           (text_[at_] == ' ' || text_[at_] == '\n' || text_[at_] == '\r' || text_[at_] == '\t')) {
      ++at_;
    }
  }
  bool peek(char c) {
    skip_space();
    return at_ < text_.size() && text_[at_] == c;
  }
  bool take(char c) {
    if (!peek(c)) return false;
    ++at_;
    return true;
  }
  bool string(std::string_view& out) {
    if (!take('"')) return false;
    const std::size_t end = text_.find('"', at_);
    if (end == std::string_view::npos) return false;
    out = text_.substr(at_, end - at_);
    if (out.find('\\') != std::string_view::npos) return false;
    at_ = end + 1;
    return true;
  }
  // The extent of a JSON number at at_: -?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?
  std::string_view number_token(bool& integral) {
    skip_space();
    const std::size_t start = at_;
    const auto digits = [&] {
      const std::size_t from = at_;
      while (at_ < text_.size() && text_[at_] >= '0' && text_[at_] <= '9') ++at_;
      return at_ - from;
    };
    if (at_ < text_.size() && text_[at_] == '-') ++at_;
    const bool leading_zero = at_ < text_.size() && text_[at_] == '0';
    const std::size_t whole = digits();
    if (whole == 0 || (leading_zero && whole > 1)) return {};
    integral = true;
    if (at_ < text_.size() && text_[at_] == '.') {
      ++at_;
      integral = false;
      if (digits() == 0) return {};
    }
    if (at_ < text_.size() && (text_[at_] == 'e' || text_[at_] == 'E')) {
      ++at_;
      integral = false;
      if (at_ < text_.size() && (text_[at_] == '+' || text_[at_] == '-')) ++at_;
      if (digits() == 0) return {};
    }
    return text_.substr(start, at_ - start);
  }
  bool integer(std::int64_t& out) {
    bool integral = false;
    const std::string_view token = number_token(integral);
    if (token.empty() || !integral) return false;
    const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), out);
    return error == std::errc() && end == token.data() + token.size();
  }
  bool number(double& out) {
    bool integral = false;
    const std::string_view token = number_token(integral);
    if (token.empty()) return false;
    const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), out);
    return error == std::errc() && end == token.data() + token.size() && std::isfinite(out);
  }

  std::string_view text_;
  std::size_t at_ = 0;
  std::size_t max_samples_;
  bool require_seq_;
  std::size_t total_ = 0;
};

}  // namespace

ParsedBatch parse_batch(std::string_view body, std::size_t max_samples, bool require_seq,
                        BatchEncoding encoding) {
  using Format = nlohmann::json::input_format_t;
  const auto [format, name] = encoding == BatchEncoding::kMessagePack
                                  ? std::pair{Format::msgpack, "MessagePack"}
                              : encoding == BatchEncoding::kCbor ? std::pair{Format::cbor, "CBOR"}
                                                                 : std::pair{Format::json, "JSON"};
  if (body.empty()) {
    throw FieldError("", std::string("expected a ") + name + " body", FieldError::Kind::kMalformed);
  }
  ParsedBatch batch;
  if (format == Format::json && FastBatchScanner(body, max_samples, require_seq).scan(batch)) {
    return batch;
  }
  batch = ParsedBatch{};
  BatchReader reader(batch, max_samples, require_seq, name);
  nlohmann::json::sax_parse(body.begin(), body.end(), &reader, format);
  return batch;
}

std::string pack_samples(const std::vector<core::Sample>& samples) {
  std::string payload(samples.size() * kPackedSampleBytes, '\0');
  char* out = payload.data();
  for (const core::Sample& sample : samples) {
    std::memcpy(out, &sample.t_ns, 8);
    out[8] = static_cast<char>(sample.sensor);
    std::memcpy(out + 9, sample.value.data(), 24);
    out += kPackedSampleBytes;
  }
  return payload;
}

std::vector<core::Sample> unpack_samples(std::string_view payload) {
  if (payload.size() % kPackedSampleBytes != 0) {
    throw std::runtime_error("corrupt batch payload of " + std::to_string(payload.size()) +
                             " bytes");
  }
  std::vector<core::Sample> samples(payload.size() / kPackedSampleBytes);
  const char* in = payload.data();
  for (core::Sample& sample : samples) {
    std::memcpy(&sample.t_ns, in, 8);
    const auto sensor = static_cast<unsigned char>(in[8]);
    if (sensor >= core::kSensorCount) throw std::runtime_error("corrupt batch payload: sensor");
    sample.sensor = static_cast<core::Sensor>(sensor);
    std::memcpy(sample.value.data(), in + 9, 24);
    in += kPackedSampleBytes;
  }
  return samples;
}

}  // namespace pedonav::formats
