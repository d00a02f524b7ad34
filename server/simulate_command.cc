#include "server/simulate_command.h"

#include <filesystem>
#include <fstream>
#include <ostream>

#include "core/simulator.h"
#include "formats/csv_writer.h"
#include "formats/summary_json.h"

namespace pedonav::server {
namespace {

bool write_file(const std::filesystem::path& path, const auto& write, std::ostream& err) {
  std::ofstream file(path);
  if (file) write(file);
  if (!file || !file.flush()) {
    err << "pedonav: error: cannot write " << path.string() << "\n";
    return false;
  }
  return true;
}

}  // namespace

int run_simulate(const SimulateOptions& options, std::ostream& out, std::ostream& err) {
  std::optional<core::WalkScenario> scenario = core::scenario_by_name(options.scenario);
  if (!scenario) {
    err << "pedonav: error: unknown scenario '" << options.scenario << "'\n";
    return 2;
  }
  scenario->seed = options.seed;
  const core::SimulatedWalk walk = core::simulate_walk(*scenario);

  const std::filesystem::path dir(options.out_dir);
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) {
    err << "pedonav: error: cannot create " << dir.string() << ": " << error.message() << "\n";
    return 1;
  }
  const bool written =
      write_file(
          dir / "accelerometer.csv",
          [&](std::ostream& file) { formats::write_csv_stream(file, walk.accelerometer); }, err) &&
      write_file(
          dir / "gyroscope.csv",
          [&](std::ostream& file) { formats::write_csv_stream(file, walk.gyroscope); }, err) &&
      write_file(
          dir / "linear_acceleration.csv",
          [&](std::ostream& file) { formats::write_csv_stream(file, walk.linear_accelerometer); },
          err) &&
      write_file(
          dir / "truth.json",
          [&](std::ostream& file) {
            file << formats::truth_to_json(*scenario, walk.truth).dump(2) << "\n";
          },
          err);
  if (!written) return 1;
  out << "wrote " << walk.accelerometer.size() << " accelerometer and " << walk.gyroscope.size()
      << " gyroscope samples (" << walk.truth.duration_s << " s, " << walk.truth.steps << " steps, "
      << walk.truth.distance_m << " m) to " << dir.string() << "\n";
  return 0;
}

}  // namespace pedonav::server
