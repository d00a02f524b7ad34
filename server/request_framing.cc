#include "server/request_framing.h"

#include <algorithm>
#include <cctype>

namespace pedonav::server {
namespace {

constexpr std::string_view kTransferEncoding = "transfer-encoding:";
constexpr std::size_t kMaxSizeDigits = 16;       // a chunk size fits in 64 bits
constexpr std::size_t kMaxSizeLineBytes = 4096;  // extensions included

int hex_value(char byte) {
  if (byte >= '0' && byte <= '9') return byte - '0';
  if (byte >= 'a' && byte <= 'f') return byte - 'a' + 10;
  if (byte >= 'A' && byte <= 'F') return byte - 'A' + 10;
  return -1;
}

}  // namespace

std::size_t RequestFraming::admit(std::string_view bytes) {
  std::size_t at = 0;
  while (at < bytes.size()) {
    if (state_ == State::kBody) return bytes.size();
    if (state_ == State::kBroken) return at;
    if (state_ == State::kData) {
      const auto n =
          static_cast<std::size_t>(std::min<unsigned long long>(data_left_, bytes.size() - at));
      at += n;
      data_left_ -= n;
      if (data_left_ == 0) state_ = State::kDataCr;
      continue;
    }
    if (!take(bytes[at])) return at;
    ++at;
  }
  return at;
}

bool RequestFraming::end_of_line() {
  const bool crlf = line_cr_;
  const std::string_view start(line_start_, std::min(line_bytes_, sizeof line_start_));
  const bool is_request_line = state_ == State::kRequestLine;
  const bool is_block_end = crlf && line_bytes_ == 1;  // the CR alone: the LF is not counted
  line_bytes_ = 0;
  line_cr_ = false;
  if (is_request_line) {
    state_ = State::kHeaderLine;
  } else if (is_block_end) {
    state_ = chunked_ ? State::kSize : State::kBody;
  } else if (crlf && start.starts_with(kTransferEncoding)) {
    chunked_ = true;
  }
  return true;
}

bool RequestFraming::take(char byte) {
  const auto broken = [this] {
    state_ = State::kBroken;
    return false;
  };
  const bool space = byte == ' ' || byte == '\t';
  if (state_ == State::kSize || state_ == State::kSizeSpace || state_ == State::kExtension) {
    if (++size_line_bytes_ > kMaxSizeLineBytes) return broken();
  }
  switch (state_) {
    case State::kRequestLine:
    case State::kHeaderLine:
      if (byte == '\n') return end_of_line();
      if (line_bytes_ < sizeof line_start_) {
        line_start_[line_bytes_] =
            static_cast<char>(std::tolower(static_cast<unsigned char>(byte)));
      }
      ++line_bytes_;
      line_cr_ = byte == '\r';
      return true;
    case State::kSize: {
      const int digit = hex_value(byte);
      if (digit >= 0) {
        if (++size_digits_ > kMaxSizeDigits) return broken();
        chunk_bytes_ = chunk_bytes_ * 16 + static_cast<unsigned long long>(digit);
        return true;
      }
      if (size_digits_ == 0) return broken();  // " 3f", "-5", ";x", "\r"
      if (byte == ';')
        state_ = State::kExtension;
      else if (space)
        state_ = State::kSizeSpace;
      else if (byte == '\r')
        state_ = State::kSizeLf;
      else
        return broken();  // "0x3f", "3f\n"
      return true;
    }
    case State::kSizeSpace:
      if (space) return true;
      if (byte != ';') return broken();
      state_ = State::kExtension;
      return true;
    case State::kExtension: {
      const auto u = static_cast<unsigned char>(byte);
      if (byte == '\r') {
        state_ = State::kSizeLf;
        return true;
      }
      return (u >= 0x20 && u != 0x7f) || byte == '\t' ? true : broken();
    }
    case State::kSizeLf:
      if (byte != '\n') return broken();
      if (chunk_bytes_ == 0) {
        state_ = State::kTrailerCr;
      } else {
        data_left_ = chunk_bytes_;
        state_ = State::kData;
      }
      return true;
    case State::kDataCr:
      if (byte != '\r') return broken();
      state_ = State::kDataLf;
      return true;
    case State::kDataLf:
      if (byte != '\n') return broken();
      size_digits_ = 0;
      size_line_bytes_ = 0;
      chunk_bytes_ = 0;
      state_ = State::kSize;
      return true;
    case State::kTrailerCr:  // trailer fields are refused, as cpp-httplib refuses them
      if (byte != '\r') return broken();
      state_ = State::kTrailerLf;
      return true;
    case State::kTrailerLf:
      if (byte != '\n') return broken();
      state_ = State::kBody;
      return true;
    case State::kData:
    case State::kBody:
      return true;
    case State::kBroken:
      return false;
  }
  return false;
}

}  // namespace pedonav::server
