#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/eval_command.h"
#include "server/healthcheck_command.h"
#include "server/process_command.h"
#include "server/pull_command.h"
#include "server/serve_command.h"
#include "server/simulate_command.h"

namespace {

using namespace pedonav::server;

std::optional<std::string> environment_variable(const std::string& name) {
  const char* value = std::getenv(name.c_str());
  return value != nullptr ? std::optional<std::string>(value) : std::nullopt;
}

CLI::App* add_process_command(CLI::App& app, ProcessOptions& options) {
  CLI::App* command = app.add_subcommand("process", "Process one recording and print a summary");
  command->add_option("--accelerometer", options.accelerometer_path, "Accelerometer CSV file");
  command->add_option("--gyroscope", options.gyroscope_path, "Gyroscope CSV file");
  command->add_option("--input", options.input,
                      "Recording: ilc/ipin log, Sensor Logger or phyphox export (folder, ZIP)");
  command->add_option("--format", options.format, "Input format (default auto: detect)")
      ->check(CLI::IsMember({"auto", "csv", "ilc", "ipin", "sensorlogger", "phyphox"}));
  command->add_option("--columns", options.columns, "Field roles, e.g. t,_,x,y,z");
  command->add_option("--gyroscope-columns", options.gyroscope_columns,
                      "Field roles of the gyroscope file");
  command->add_option("--time-unit", options.time_unit, "s, ms, us or ns (default: detect)")
      ->check(CLI::IsMember({"s", "ms", "us", "ns"}));
  command->add_option("--skip-lines", options.skip_lines,
                      "Lines to skip at the start of the accelerometer file");
  command->add_option("--gyroscope-skip-lines", options.gyroscope_skip_lines,
                      "Lines to skip at the start of the gyroscope file");
  command->add_flag("--linear-acceleration", options.linear_acceleration,
                    "The accelerometer file holds linear acceleration (gravity removed)");
  command->add_option("--mode", options.mode, "default or paper")
      ->check(CLI::IsMember({"default", "paper"}));
  command->add_option("--step-length", options.step_length_m, "Step length in metres")
      ->check(CLI::PositiveNumber);
  command
      ->add_option("--magnetic-heading", options.magnetic_heading_s,
                   "Pull the heading towards a clean magnetic field, time constant in s")
      ->check(CLI::PositiveNumber);
  CLI::Option* calibration = command->add_option("--calibration", options.calibration_path,
                                                 "Calibration JSON file (K and b per sensor)");
  CLI::Option* preset =
      command->add_option("--preset", options.preset, "Calibration preset: saleh2012, identity")
          ->check(CLI::IsMember({"saleh2012", "identity"}));
  calibration->excludes(preset);
  command->add_flag("--json", options.json, "Print one JSON object");
  command->add_option("--trajectory", options.trajectory_path, "Write the step track as CSV");
  return command;
}

CLI::App* add_simulate_command(CLI::App& app, SimulateOptions& options) {
  CLI::App* command = app.add_subcommand("simulate", "Write a synthetic walk with known truth");
  command->add_option("--scenario", options.scenario, "corridor or square")
      ->check(CLI::IsMember({"corridor", "square"}));
  command->add_option("--out", options.out_dir, "Output folder")->required();
  command->add_option("--seed", options.seed, "Random seed");
  return command;
}

CLI::App* add_eval_command(CLI::App& app, EvalOptions& options) {
  CLI::App* command =
      app.add_subcommand("eval", "Run every recording of a manifest and compare with its truth");
  command->add_option("--manifest", options.manifest_path, "Manifest JSON file")->required();
  command->add_option("--mode", options.mode, "default or paper")
      ->check(CLI::IsMember({"default", "paper"}));
  command->add_option("--step-length", options.step_length_m, "Step length in metres")
      ->check(CLI::PositiveNumber);
  command
      ->add_option("--magnetic-heading", options.magnetic_heading_s,
                   "Pull the heading towards a clean magnetic field, time constant in s")
      ->check(CLI::PositiveNumber);
  command->add_option("--json", options.json_path, "Write the JSON report to FILE (- for stdout)");
  command->add_option("--markdown", options.markdown_path, "Write the Markdown report (- stdout)");
  command->add_flag("--strict", options.strict, "Exit 1 when a recording fails to import");
  command->add_option("--baseline", options.baseline_path,
                      "Recorded summaries: exit 3 when accuracy regressed");
  command->add_flag("--cross-validate", options.cross_validate,
                    "Leave one set out: fit the default mode's constants on the other sets");
  command
      ->add_option("--length-model", options.length_model,
                   "Step-length model --cross-validate fits")
      ->check(CLI::IsMember({"constant", "weinberg", "cadence"}));
  command->add_option("--grid", options.grids,
                      "NAME=V1,V2,...: the values --cross-validate tries for a knob");
  command->add_flag("--linear-acceleration", options.linear_acceleration,
                    "Score each walk as a linear-acceleration (without g) recording of it");
  command->add_option("--fixes", options.fixes,
                      "every=K|ends|first[,noise=SIGMA_M][,outliers=FRACTION][,seed=N]: give "
                      "those reference positions as fixes and score the others");
  command->add_option("--fix-filter", options.fix_filter,
                      "NAME=VALUE,...: other settings of the fixes filter (docs/fixes.md)");
  return command;
}

CLI::App* add_pull_command(CLI::App& app, PullOptions& options) {
  CLI::App* command = app.add_subcommand(
      "pull", "Pull live data from a phone app's server (phyphox remote access) into pedonav");
  command->add_option("app", options.app, "The app: phyphox")
      ->required()
      ->check(CLI::IsMember({"phyphox"}));
  command->add_option("url", options.phone_url, "The phone's address as the app shows it")
      ->required();
  CLI::Option* server =
      command->add_option("--server", options.server_url, "Post to a new session on this pedonav");
  command->add_option("--api-key", options.api_key, "Its API key")->envname("PEDONAV_API_KEY");
  command->add_option("--name", options.name, "The session's name");
  command->add_option("--device-id", options.device_id, "The session's device id");
  command->add_option("--out", options.out_dir, "Or write DIR/accelerometer.csv, gyroscope.csv")
      ->excludes(server);
  command->add_option("--interval", options.interval_s, "Seconds between polls (default 0.3)")
      ->check(CLI::Range(0.01, 10.0));
  command
      ->add_option("--give-up", options.give_up_s,
                   "Stop when the phone has not answered for this many seconds (300)")
      ->check(CLI::PositiveNumber);
  command->add_option("--accelerometer-buffers", options.accelerometer_buffers,
                      "X,Y,Z,TIME buffers of a custom experiment (default: from /config)");
  command->add_option("--gyroscope-buffers", options.gyroscope_buffers,
                      "X,Y,Z,TIME buffers of its gyroscope");
  return command;
}

std::atomic<bool> interrupted{false};
// The first signal asks for a clean stop; a second one stops at once (the default action).
void interrupt(int signal) {
  interrupted.store(true);
  std::signal(signal, SIG_DFL);
}

CLI::App* add_healthcheck_command(CLI::App& app, HealthcheckOptions& options) {
  CLI::App* command = app.add_subcommand(
      "healthcheck", "Exit 0 when the server answers its readiness check (for HEALTHCHECK)");
  command->add_option("--url", options.url,
                      "Default: http://127.0.0.1:$PEDONAV_PORT/readyz (https with "
                      "PEDONAV_TLS_CERT)");
  command->add_option("--timeout", options.timeout_s, "Seconds to connect, and to answer")
      ->check(CLI::Range(1, 300));
  command->add_flag("--insecure", options.insecure, "https: skip certificate verification");
  return command;
}

}  // namespace

// Wiring only: parse the command line and hand over to the subcommand.
int main(int argc, char** argv) {
  // `serve` parses its own flags and PEDONAV_* variables (server/serve_config.h).
  if (argc >= 2 && std::string_view(argv[1]) == "serve") {
    const std::vector<std::string> args(argv + 2, argv + argc);
    return run_serve(args, environment_variable, argv[0]);
  }

  CLI::App app{"pedonav: pedestrian dead reckoning from phone accelerometer and gyroscope"};
  app.require_subcommand(1);
  app.add_subcommand("serve", "Run the HTTP service (pedonav serve --help)");
  ProcessOptions process;
  SimulateOptions simulate;
  EvalOptions eval;
  HealthcheckOptions health;
  PullOptions pull;
  const CLI::App* process_cmd = add_process_command(app, process);
  const CLI::App* simulate_cmd = add_simulate_command(app, simulate);
  const CLI::App* eval_cmd = add_eval_command(app, eval);
  const CLI::App* health_cmd = add_healthcheck_command(app, health);
  const CLI::App* pull_cmd = add_pull_command(app, pull);

  CLI11_PARSE(app, argc, argv);
  if (*process_cmd) return run_process(process, std::cout, std::cerr);
  if (*simulate_cmd) return run_simulate(simulate, std::cout, std::cerr);
  if (*eval_cmd) return run_eval(eval, std::cout, std::cerr);
  if (*health_cmd) return run_healthcheck(health, environment_variable, std::cout, std::cerr);
  if (*pull_cmd) {
    // Ctrl-C (or SIGTERM) stops the pull cleanly: the last samples are handed on, the session
    // ended.
    std::signal(SIGINT, interrupt);
    std::signal(SIGTERM, interrupt);
    return run_pull(pull, interrupted, std::cout, std::cerr);
  }
  return 2;
}
