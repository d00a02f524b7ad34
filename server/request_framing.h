#pragma once

#include <cstddef>
#include <string_view>

namespace pedonav::server {

// Follows the bytes of one request as cpp-httplib's parser takes them from the socket, and stops
// the first byte that breaks chunked framing. cpp-httplib 0.11.4 reads a chunk size with strtoul,
// so it takes "0x3f", " 3f" and "-5" (the last as 2^64 - 5 bytes: the read then waits for the
// timeout), and it accepts a bare LF, or anything, after a chunk's data. A proxy in front that
// reads such a body differently could smuggle a request inside it.
//
// The header block is read as cpp-httplib reads it: lines ending in LF, a header counted only when
// its line ends in CRLF, the block ending at the first empty CRLF line. A body is held to chunked
// framing when a header line names Transfer-Encoding (whatever its value: the adapter refuses,
// before any body is read, every value but "chunked"). The grammar is RFC 9112 §7.1, strictly:
// chunk-size 1*16HEXDIG, then optional whitespace and ";" extensions, CRLF; the data; CRLF; the
// last chunk "0" with no trailer fields. Other bodies (Content-Length) pass as they are.
class RequestFraming {
 public:
  // The next byte is the first of a new request.
  void reset() { *this = RequestFraming(); }
  // How many of `bytes`, the next ones the parser is given, are well framed: all of them, or
  // those before the first that breaks the framing (from then on broken() is true, and none is).
  std::size_t admit(std::string_view bytes);
  bool broken() const { return state_ == State::kBroken; }

 private:
  enum class State {
    kRequestLine,  // the request line, whatever it holds (the parser judges it)
    kHeaderLine,   // a header line, or the empty line that ends the block
    kSize,         // the hex digits of a chunk size
    kSizeSpace,    // whitespace after the size: only ";" may follow
    kExtension,    // a chunk extension, up to CR
    kSizeLf,       // the LF after a chunk-size line's CR
    kData,         // `data_left_` bytes of chunk data
    kDataCr,       // the CRLF after a chunk's data
    kDataLf,
    kTrailerCr,  // after the last chunk: the empty line that ends the body
    kTrailerLf,
    kBody,  // the rest is not chunked, or the chunked body has ended
    kBroken,
  };
  bool take(char byte);  // false when `byte` breaks the framing (state_ is then kBroken)
  bool end_of_line();    // a request or header line has ended (its LF taken)

  State state_ = State::kRequestLine;
  bool chunked_ = false;
  // The current header line: its length before the LF, its first bytes (enough to recognise the
  // header's name) lower-cased, and whether its last byte was CR.
  std::size_t line_bytes_ = 0;
  char line_start_[24] = {};
  bool line_cr_ = false;
  std::size_t size_digits_ = 0;      // of the current chunk size
  std::size_t size_line_bytes_ = 0;  // the chunk-size line so far, extensions included
  unsigned long long chunk_bytes_ = 0;
  unsigned long long data_left_ = 0;
};

}  // namespace pedonav::server
