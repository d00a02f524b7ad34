#include "formats/zip_reader.h"

#include <zlib.h>

#include <string_view>

#include "formats/import_error.h"

namespace pedonav::formats {
namespace {

constexpr std::uint64_t kMaxArchiveBytes = std::uint64_t{1} << 30;
constexpr std::uint64_t kMaxMemberBytes = std::uint64_t{1} << 28;
constexpr std::uint32_t kEndSignature = 0x06054b50;
constexpr std::uint32_t kCentralSignature = 0x02014b50;
constexpr std::uint32_t kLocalSignature = 0x04034b50;
constexpr std::size_t kEndBytes = 22;
constexpr std::size_t kCentralBytes = 46;
constexpr std::size_t kLocalBytes = 30;
constexpr std::size_t kMaxCommentBytes = 0xffff;

// Little-endian fields of the archive, bounds-checked against its size.
class Bytes {
 public:
  Bytes(std::string_view data, const std::string& name) : data_(data), name_(name) {}

  std::uint32_t u32(std::uint64_t at) const { return static_cast<std::uint32_t>(le(at, 4)); }
  std::uint16_t u16(std::uint64_t at) const { return static_cast<std::uint16_t>(le(at, 2)); }
  void require(std::uint64_t at, std::uint64_t count, const std::string& what) const {
    if (at > data_.size() || count > data_.size() - at) {
      throw ImportError(name_, 0,
                        what + " lies beyond the end of the file; the archive is truncated");
    }
  }

 private:
  std::uint64_t le(std::uint64_t at, int count) const {
    require(at, static_cast<std::uint64_t>(count), "a ZIP header");
    std::uint64_t value = 0;
    for (int i = count - 1; i >= 0; --i) {
      value = (value << 8) | static_cast<unsigned char>(data_[at + static_cast<std::uint64_t>(i)]);
    }
    return value;
  }

  std::string_view data_;
  const std::string& name_;
};

}  // namespace

ZipArchive::ZipArchive(const Source& archive) : name_(archive.name), data_(archive.bytes) {
  const Bytes bytes(data_, name_);
  if (data_.size() > kMaxArchiveBytes) {
    throw ImportError(name_, 0, "archive larger than 1 GiB; expected an export");
  }
  if (data_.size() < kEndBytes) {
    throw ImportError(name_, 0, "too short for a ZIP archive; expected a .zip export");
  }
  // The end record is the last 22 bytes plus a comment of up to 64 KiB.
  std::uint64_t end = data_.size() - kEndBytes;
  const std::uint64_t lowest = end > kMaxCommentBytes ? end - kMaxCommentBytes : 0;
  while (bytes.u32(end) != kEndSignature) {
    if (end == lowest) {
      throw ImportError(name_, 0, "no ZIP end of central directory record; not a ZIP archive");
    }
    --end;
  }
  const std::uint16_t disk = bytes.u16(end + 4);
  const std::uint16_t directory_disk = bytes.u16(end + 6);
  const std::uint16_t count = bytes.u16(end + 10);
  const std::uint32_t directory_offset = bytes.u32(end + 16);
  if (disk != 0 || directory_disk != 0) {
    throw ImportError(name_, 0, "split (multi-disk) ZIP archives are not supported");
  }
  if (count == 0xffff || directory_offset == 0xffffffff) {
    throw ImportError(name_, 0, "ZIP64 archives are not supported; expected a plain ZIP export");
  }
  std::uint64_t at = directory_offset;
  for (std::uint16_t i = 0; i < count; ++i) {
    bytes.require(at, kCentralBytes, "the central directory");
    if (bytes.u32(at) != kCentralSignature) {
      throw ImportError(
          name_, 0,
          "corrupt ZIP central directory (entry " + std::to_string(i + 1) + " has no signature)");
    }
    const std::uint16_t flags = bytes.u16(at + 8);
    Entry entry;
    entry.method = bytes.u16(at + 10);
    entry.crc32 = bytes.u32(at + 16);
    entry.compressed_size = bytes.u32(at + 20);
    entry.size = bytes.u32(at + 24);
    const std::uint16_t name_bytes = bytes.u16(at + 28);
    const std::uint16_t extra_bytes = bytes.u16(at + 30);
    const std::uint16_t comment_bytes = bytes.u16(at + 32);
    entry.local_header_offset = bytes.u32(at + 42);
    bytes.require(at + kCentralBytes, name_bytes, "a member name");
    entry.name = std::string(data_.substr(at + kCentralBytes, name_bytes));
    at += kCentralBytes + name_bytes + extra_bytes + comment_bytes;
    if ((flags & 1u) != 0) {
      throw ImportError(name_ + ":" + entry.name, 0, "encrypted ZIP members are not supported");
    }
    if (entry.compressed_size == 0xffffffff || entry.size == 0xffffffff ||
        entry.local_header_offset == 0xffffffff) {
      throw ImportError(name_ + ":" + entry.name, 0, "ZIP64 members are not supported");
    }
    if (!entry.name.empty() && entry.name.back() != '/') entries_.push_back(std::move(entry));
  }
}

std::string ZipArchive::read(const Entry& entry) const {
  const std::string member = name_ + ":" + entry.name;
  const Bytes bytes(data_, member);
  const std::uint64_t at = entry.local_header_offset;
  bytes.require(at, kLocalBytes, "a local header");
  if (bytes.u32(at) != kLocalSignature) {
    throw ImportError(member, 0, "corrupt ZIP archive: no local header where the directory says");
  }
  const std::uint64_t data_at = at + kLocalBytes + bytes.u16(at + 26) + bytes.u16(at + 28);
  bytes.require(data_at, entry.compressed_size, "the member's data");
  if (entry.size > kMaxMemberBytes) {
    throw ImportError(member, 0, "member larger than 256 MiB; expected a sensor export");
  }
  const auto* const input = reinterpret_cast<const Bytef*>(data_.data() + data_at);
  std::string out;
  if (entry.method == 0) {
    if (entry.compressed_size != entry.size) {
      throw ImportError(member, 0, "stored member whose sizes differ; the archive is corrupt");
    }
    out = std::string(data_.substr(data_at, entry.size));
  } else if (entry.method == 8) {
    out.resize(entry.size);
    z_stream stream{};
    if (inflateInit2(&stream, -MAX_WBITS) != Z_OK) throw ImportError(member, 0, "zlib failed");
    stream.next_in = const_cast<Bytef*>(input);
    stream.avail_in = static_cast<uInt>(entry.compressed_size);
    stream.next_out = reinterpret_cast<Bytef*>(out.data());
    stream.avail_out = static_cast<uInt>(out.size());
    const int result = inflate(&stream, Z_FINISH);
    const uLong produced = stream.total_out;
    inflateEnd(&stream);
    if (result != Z_STREAM_END || produced != entry.size) {
      throw ImportError(member, 0,
                        "cannot inflate: the data is corrupt or larger than its declared size");
    }
  } else {
    throw ImportError(member, 0,
                      "compression method " + std::to_string(entry.method) +
                          " is not supported; expected stored (0) or deflated (8)");
  }
  const uLong crc = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(out.data()),
                          static_cast<uInt>(out.size()));
  if (crc != entry.crc32) throw ImportError(member, 0, "CRC-32 mismatch: the member is corrupt");
  return out;
}

bool looks_like_zip(std::string_view bytes) {
  return bytes.starts_with(std::string_view("PK\x03\x04", 4)) ||
         bytes.starts_with(std::string_view("PK\x05\x06", 4));
}

}  // namespace pedonav::formats
