#pragma once

// Inputs for the fuzz targets of exports and of the server. A scratch folder per process (for
// sensorlogger_folder_fuzz's folder and the servers' databases), on /dev/shm when there is one
// (tmpfs: a million inputs never touch the disk), removed at exit. An export (folder or ZIP
// bytes) is given in one input as members: a line "== NAME" starts a stored member,
// "==z NAME" a deflated one, and the lines up to the next such line are its content, so the
// fuzzer mutates the CSVs inside instead of fighting the archive's CRC-32s.
#include <unistd.h>
#include <zlib.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace pedonav::fuzz {

namespace fs = std::filesystem;

inline const fs::path& scratch_dir() {
  static const fs::path dir = [] {
    std::error_code error;
    const fs::path base =
        fs::is_directory("/dev/shm", error) ? fs::path("/dev/shm") : fs::temp_directory_path();
    const fs::path path = base / ("pedonav-fuzz-" + std::to_string(getpid()));
    fs::create_directories(path);
    return path;
  }();
  static const bool registered = [] {
    std::atexit([] {
      std::error_code error;
      fs::remove_all(scratch_dir(), error);
    });
    return true;
  }();
  static_cast<void>(registered);
  return dir;
}

inline std::string write_file(const fs::path& path, std::string_view content) {
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(content.data(), static_cast<std::streamsize>(content.size()));
  return path.string();
}

struct Member {
  std::string name;
  std::string content;
  bool deflated = false;
};

inline std::vector<Member> split_members(std::string_view data) {
  std::vector<Member> members;
  while (!data.empty()) {
    const std::size_t end = data.find('\n');
    const std::string_view line = data.substr(0, end);
    data = end == std::string_view::npos ? std::string_view() : data.substr(end + 1);
    if (line.starts_with("== ") || line.starts_with("==z ")) {
      const bool deflated = line[2] == 'z';
      members.push_back({std::string(line.substr(deflated ? 4 : 3)), "", deflated});
    } else if (!members.empty()) {
      members.back().content.append(line).append(end == std::string_view::npos ? "" : "\n");
    }
  }
  return members;
}

// A member name as a relative path inside the folder: at most one level below it, and only
// characters a phone app would write.
inline std::string folder_name(const std::string& name) {
  std::string safe;
  bool slash = false;
  for (const char c : name.substr(0, 64)) {
    const bool plain = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                       c == '_' || c == '-' || (c == '.' && !safe.ends_with('.'));
    if (c == '/' && !slash && !safe.empty()) {
      slash = true;
      safe += c;
    } else {
      safe += plain ? c : '_';
    }
  }
  if (safe.empty() || safe.ends_with('/') || safe.starts_with('.')) safe.insert(0, "f");
  return safe;
}

// Replaces `dir` by a folder holding the members (a later member of the same name wins).
inline std::string write_folder(const fs::path& dir, const std::vector<Member>& members) {
  std::error_code error;
  fs::remove_all(dir, error);
  fs::create_directories(dir);
  for (const Member& member : members) {
    const fs::path path = dir / folder_name(member.name);
    fs::create_directories(path.parent_path(), error);
    if (!error && !fs::is_directory(path, error)) write_file(path, member.content);
  }
  return dir.string();
}

inline void put_le(std::string& out, std::uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) out += static_cast<char>((value >> (8 * i)) & 0xff);
}

inline std::string deflate_raw(const std::string& data) {
  z_stream stream{};
  deflateInit2(&stream, Z_DEFAULT_COMPRESSION, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY);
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

// A well-formed ZIP archive (PKWARE APPNOTE) of the members, names as given.
inline std::string zip_archive(const std::vector<Member>& members) {
  std::string archive;
  std::string directory;
  for (const Member& member : members) {
    const std::string data = member.deflated ? deflate_raw(member.content) : member.content;
    const auto crc =
        crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(member.content.data()),
              static_cast<uInt>(member.content.size()));
    const std::uint16_t method = member.deflated ? 8 : 0;
    const std::size_t offset = archive.size();
    const std::size_t name_size = member.name.size() & 0xffff;
    const std::string name = member.name.substr(0, name_size);
    put_le(archive, 0x04034b50, 4);
    put_le(archive, 20, 2);
    put_le(archive, 0, 2);
    put_le(archive, method, 2);
    put_le(archive, 0, 4);  // time, date
    put_le(archive, crc, 4);
    put_le(archive, data.size(), 4);
    put_le(archive, member.content.size(), 4);
    put_le(archive, name_size, 2);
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
    put_le(directory, member.content.size(), 4);
    put_le(directory, name_size, 2);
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

}  // namespace pedonav::fuzz
