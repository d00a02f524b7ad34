#pragma once

#include <string>
#include <string_view>

namespace pedonav::formats {

// A file to import, as bytes with the name errors give it: on the command line the path it was
// read from ("walk/accelerometer.csv"), in the service the upload's part ("recording"), so that an
// ImportError reads "NAME:LINE: REASON" either way. The bytes belong to the caller and must outlive
// every reader given the Source (a ZipArchive, ExportFiles, LineReader keep views into them).
struct Source {
  std::string_view bytes;
  std::string name;
};

}  // namespace pedonav::formats
