#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "formats/export_files.h"
#include "formats/recording.h"
#include "formats/source.h"

namespace pedonav::formats {

// The column delimiter of a phyphox header line (',', ';' or '\t'), or nullopt when the line is not
// one: its first column is "Time (<unit>)" ("Time (s)" in every phyphox export), quoted (as phyphox
// writes it) or not (as a spreadsheet saves it again), followed by the delimiter.
std::optional<char> phyphox_delimiter(std::string_view header);

// Reads a phyphox CSV export: one CSV file or a ZIP archive of the export (from its bytes, told
// apart by the ZIP signature), or the export's files (a folder's or a ZIP's: one CSV per export
// set; of meta/ only device.csv is read, the phone's model and system going into the notes).
// The header names each column, quoted or not, with its unit ("Time (s)", "Acceleration x (m/s^2)",
// "Gyroscope z (rad/s)"); values are in E-notation with a decimal point or comma, separated by
// commas, semicolons or tabs (detected from the header); shorter columns are padded with NaN. Each
// time column starts a group of the columns after it, so one file may hold several sensors, each
// with its own time column. A group with x, y and z of acceleration (with g), gyroscope or magnetic
// field becomes that sensor's stream, scaled to canonical units from the header's unit (g, deg/s,
// nT, mT are converted); rows where the group's time is NaN are padding, and samples with a NaN
// value are skipped and counted. All sensors share phyphox's experiment clock. phyphox writes
// Android's axes and signs on both platforms. Linear acceleration ("Acceleration (without g)") is
// the accelerometer only when the export has none with g: gravity is put back along the steps'
// bounce (formats/linear_acceleration.h) and the notes say so. Throws
// ImportError naming the file and line for a malformed header or cell or a time going back, and
// naming the export when it holds no acceleration.
Recording read_phyphox(const Source& source);
Recording read_phyphox(const ExportFiles& files);

}  // namespace pedonav::formats
