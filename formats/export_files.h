#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "formats/zip_reader.h"

namespace pedonav::formats {

// The files of an app's export (Sensor Logger, phyphox), given as its folder or as a ZIP archive of
// it. Files are listed from the top level and one folder below (archives often wrap a folder) and
// found by base name, ignoring case. Contents are read whole: exports are a few MB.
class ExportFiles {
 public:
  // A directory or a ZIP file; throws ImportError when it is neither or cannot be read.
  explicit ExportFiles(const std::string& path);

  const std::vector<std::string>& files() const { return files_; }  // relative, '/'-separated
  // The first file whose base name equals base_name (ignoring case).
  std::optional<std::string> find(std::string_view base_name) const;
  std::string read(const std::string& file) const;
  // How messages name a file: "DIR/Accelerometer.csv" or "export.zip:Accelerometer.csv".
  std::string display_name(const std::string& file) const;

 private:
  std::string path_;
  std::optional<ZipArchive> zip_;
  std::vector<std::string> files_;
};

// The part of a '/'-separated path after its last '/'.
std::string_view base_name(std::string_view path);

}  // namespace pedonav::formats
