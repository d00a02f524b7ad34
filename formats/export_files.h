#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "formats/source.h"
#include "formats/zip_reader.h"

namespace pedonav::formats {

// The files of an app's export (Sensor Logger, phyphox), given as a ZIP archive of it (its bytes:
// an upload, or a .zip the command line read) or, on the command line, as its folder. Files are
// listed from the top level and one folder below (archives often wrap a folder) and found by base
// name, ignoring case. Contents are read whole: exports are a few MB.
class ExportFiles {
 public:
  // The archive's members; throws ImportError when the bytes are not a readable ZIP archive.
  // archive.bytes must outlive this.
  explicit ExportFiles(const Source& archive);
  // The folder's files, read from disk when asked for; throws ImportError when it cannot be listed.
  static ExportFiles folder(const std::string& path);

  const std::string& name() const { return name_; }  // the archive's name or the folder's path
  bool is_folder() const { return !zip_; }
  const std::vector<std::string>& files() const { return files_; }  // relative, '/'-separated
  // The first file whose base name equals base_name (ignoring case).
  std::optional<std::string> find(std::string_view base_name) const;
  std::string read(const std::string& file) const;
  // How messages name a file: "DIR/Accelerometer.csv" or "export.zip:Accelerometer.csv".
  std::string display_name(const std::string& file) const;

 private:
  ExportFiles() = default;

  std::string name_;
  std::optional<ZipArchive> zip_;
  std::vector<std::string> files_;
};

// The part of a '/'-separated path after its last '/'.
std::string_view base_name(std::string_view path);

}  // namespace pedonav::formats
