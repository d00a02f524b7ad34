#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "formats/source.h"

namespace pedonav::formats {

// Reads the members of a ZIP archive (PKWARE APPNOTE) such as a phone app's export: the central
// directory at the end of the file, then each member's data, stored (method 0) or deflated
// (method 8, inflated with zlib), checked against its CRC-32. The archive is read from its bytes
// (an upload's part, or a file the caller read), which must outlive it; it is bounded to 1 GiB,
// and a member to 256 MiB inflated. ZIP64, encrypted or split archives and other compression
// methods are rejected with an ImportError naming the archive (and member): "NAME:MEMBER".
class ZipArchive {
 public:
  struct Entry {
    std::string name;  // path inside the archive, '/'-separated
    std::uint16_t method = 0;
    std::uint32_t crc32 = 0;
    std::uint64_t compressed_size = 0;
    std::uint64_t size = 0;
    std::uint64_t local_header_offset = 0;
  };

  explicit ZipArchive(const Source& archive);

  const std::vector<Entry>& entries() const { return entries_; }  // files only, not folders
  std::string read(const Entry& entry) const;

 private:
  std::string name_;
  std::string_view data_;
  std::vector<Entry> entries_;
};

// True when the bytes start with a ZIP signature ("PK\3\4" or the empty archive's "PK\5\6").
bool looks_like_zip(std::string_view bytes);

}  // namespace pedonav::formats
