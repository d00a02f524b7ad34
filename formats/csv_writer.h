#pragma once

#include <ostream>
#include <span>
#include <vector>

#include "core/sample.h"

namespace pedonav::formats {

// Writes samples in the two-file CSV format (one file per sensor): a `t,x,y,z` header, then one
// line per sample with t in seconds and exactly 9 decimals (formatted from the integer t_ns, so
// epoch timestamps survive exactly) and values with 10 significant digits (relative error below
// 1e-9). read_csv_stream of the output, with time unit s or detected, gives back the same t_ns.
// The sensor is not written: it is implied by the file. Write failures are left in out's state.
void write_csv_stream(std::ostream& out, const std::vector<core::Sample>& samples);

// The same in pieces, for a file written as samples arrive: the header once, then rows.
void write_csv_header(std::ostream& out);
void write_csv_rows(std::ostream& out, std::span<const core::Sample> samples);

}  // namespace pedonav::formats
