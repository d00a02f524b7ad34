#pragma once

// Files the importer tests write for themselves: a fresh folder per test, text files, and ZIP
// archives (stored or deflated with zlib) built byte by byte as PKWARE APPNOTE describes them, as
// bytes or written to a file.
#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

namespace pedonav::formats::testing {

namespace fs = std::filesystem;

// A folder under the test temp dir named after the running test, emptied first.
inline fs::path test_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir =
      fs::path(::testing::TempDir()) / (std::string("pedonav_") + info->test_suite_name() + "_" +
                                        info->name() + "_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

inline std::string write_file(const fs::path& path, const std::string& content) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << content;
  return path.string();
}

inline void put_le(std::string& out, std::uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) out += static_cast<char>((value >> (8 * i)) & 0xff);
}

// Deflates with zlib; window_bits picks the framing: -MAX_WBITS raw (ZIP), MAX_WBITS + 16 gzip.
inline std::string deflate_with(const std::string& data, int window_bits) {
  z_stream stream{};
  deflateInit2(&stream, Z_BEST_COMPRESSION, Z_DEFLATED, window_bits, 8, Z_DEFAULT_STRATEGY);
  std::string out(deflateBound(&stream, static_cast<uLong>(data.size())), '\0');
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  stream.avail_in = static_cast<uInt>(data.size());
  stream.next_out = reinterpret_cast<Bytef*>(out.data());
  stream.avail_out = static_cast<uInt>(out.size());
  deflate(&stream, Z_FINISH);
  out.resize(stream.total_out);
  deflateEnd(&stream);
  return out;
}

inline std::string deflate_raw(const std::string& data) { return deflate_with(data, -MAX_WBITS); }
inline std::string gzip(const std::string& data) { return deflate_with(data, MAX_WBITS + 16); }

// A ZIP archive of (name, content) members, deflated or stored.
inline std::string zip_archive(const std::vector<std::pair<std::string, std::string>>& members,
                               bool deflated = true) {
  std::string archive;
  std::string directory;
  for (const auto& [name, content] : members) {
    const std::string data = deflated ? deflate_raw(content) : content;
    const auto crc = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(content.data()),
                           static_cast<uInt>(content.size()));
    const std::uint16_t method = deflated ? 8 : 0;
    const std::size_t offset = archive.size();
    put_le(archive, 0x04034b50, 4);
    put_le(archive, 20, 2);
    put_le(archive, 0, 2);
    put_le(archive, method, 2);
    put_le(archive, 0, 4);  // time, date
    put_le(archive, crc, 4);
    put_le(archive, data.size(), 4);
    put_le(archive, content.size(), 4);
    put_le(archive, name.size(), 2);
    put_le(archive, 0, 2);
    archive += name + data;
    put_le(directory, 0x02014b50, 4);
    put_le(directory, 20, 2);
    put_le(directory, 20, 2);
    put_le(directory, 0, 2);
    put_le(directory, method, 2);
    put_le(directory, 0, 4);
    put_le(directory, crc, 4);
    put_le(directory, data.size(), 4);
    put_le(directory, content.size(), 4);
    put_le(directory, name.size(), 2);
    for (const int bytes : {2, 2, 2, 2, 4}) put_le(directory, 0, bytes);  // extra ... external
    put_le(directory, offset, 4);
    directory += name;
  }
  const std::size_t directory_offset = archive.size();
  archive += directory;
  put_le(archive, 0x06054b50, 4);
  put_le(archive, 0, 4);
  put_le(archive, members.size(), 2);
  put_le(archive, members.size(), 2);
  put_le(archive, directory.size(), 4);
  put_le(archive, directory_offset, 4);
  put_le(archive, 0, 2);
  return archive;
}

// Writes zip_archive(members, deflated) to path; returns the path.
inline std::string write_zip(const fs::path& path,
                             const std::vector<std::pair<std::string, std::string>>& members,
                             bool deflated = true) {
  return write_file(path, zip_archive(members, deflated));
}

inline ::testing::AssertionResult contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' does not contain '" << part << "'";
}

}  // namespace pedonav::formats::testing
