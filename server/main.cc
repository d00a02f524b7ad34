#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/eval_command.h"
#include "server/healthcheck_command.h"
#include "server/process_command.h"
#include "server/serve_command.h"
#include "server/simulate_command.h"

// Wiring only: parse the command line and hand over to the subcommand.
int main(int argc, char** argv) {
  // `serve` parses its own flags and PEDONAV_* variables (server/serve_config.h).
  if (argc >= 2 && std::string_view(argv[1]) == "serve") {
    const std::vector<std::string> args(argv + 2, argv + argc);
    return pedonav::server::run_serve(
        args,
        [](const std::string& name) -> std::optional<std::string> {
          const char* value = std::getenv(name.c_str());
          return value != nullptr ? std::optional<std::string>(value) : std::nullopt;
        },
        argv[0]);
  }

  CLI::App app{"pedonav: pedestrian dead reckoning from phone accelerometer and gyroscope"};
  app.require_subcommand(1);
  app.add_subcommand("serve", "Run the HTTP service (pedonav serve --help)");

  pedonav::server::ProcessOptions process;
  CLI::App* process_cmd =
      app.add_subcommand("process", "Process one recording and print a summary");
  process_cmd->add_option("--accelerometer", process.accelerometer_path, "Accelerometer CSV file");
  process_cmd->add_option("--gyroscope", process.gyroscope_path, "Gyroscope CSV file");
  process_cmd->add_option("--input", process.input,
                          "Recording: ilc/ipin log, Sensor Logger or phyphox export (folder, ZIP)");
  process_cmd->add_option("--format", process.format, "Input format (default auto: detect)")
      ->check(CLI::IsMember({"auto", "csv", "ilc", "ipin", "sensorlogger", "phyphox"}));
  process_cmd->add_option("--columns", process.columns, "Field roles, e.g. t,_,x,y,z");
  process_cmd->add_option("--gyroscope-columns", process.gyroscope_columns,
                          "Field roles of the gyroscope file");
  process_cmd->add_option("--time-unit", process.time_unit, "s, ms, us or ns (default: detect)")
      ->check(CLI::IsMember({"s", "ms", "us", "ns"}));
  process_cmd->add_option("--skip-lines", process.skip_lines, "Lines to skip at the start");
  process_cmd->add_option("--mode", process.mode, "default or paper")
      ->check(CLI::IsMember({"default", "paper"}));
  process_cmd->add_option("--step-length", process.step_length_m, "Step length in metres")
      ->check(CLI::PositiveNumber);
  CLI::Option* calibration = process_cmd->add_option("--calibration", process.calibration_path,
                                                     "Calibration JSON file (K and b per sensor)");
  CLI::Option* preset =
      process_cmd->add_option("--preset", process.preset, "Calibration preset: saleh2012, identity")
          ->check(CLI::IsMember({"saleh2012", "identity"}));
  calibration->excludes(preset);
  process_cmd->add_flag("--json", process.json, "Print one JSON object");
  process_cmd->add_option("--trajectory", process.trajectory_path, "Write the step track as CSV");

  pedonav::server::SimulateOptions simulate;
  CLI::App* simulate_cmd =
      app.add_subcommand("simulate", "Write a synthetic walk with known truth");
  simulate_cmd->add_option("--scenario", simulate.scenario, "corridor or square")
      ->check(CLI::IsMember({"corridor", "square"}));
  simulate_cmd->add_option("--out", simulate.out_dir, "Output folder")->required();
  simulate_cmd->add_option("--seed", simulate.seed, "Random seed");

  pedonav::server::EvalOptions eval;
  CLI::App* eval_cmd =
      app.add_subcommand("eval", "Run every recording of a manifest and compare with its truth");
  eval_cmd->add_option("--manifest", eval.manifest_path, "Manifest JSON file")->required();
  eval_cmd->add_option("--mode", eval.mode, "default or paper")
      ->check(CLI::IsMember({"default", "paper"}));
  eval_cmd->add_option("--step-length", eval.step_length_m, "Step length in metres")
      ->check(CLI::PositiveNumber);
  eval_cmd->add_option("--json", eval.json_path, "Write the JSON report to FILE (- for stdout)");
  eval_cmd->add_option("--markdown", eval.markdown_path, "Write the Markdown report (- stdout)");
  eval_cmd->add_flag("--strict", eval.strict, "Exit 1 when a recording fails to import");
  eval_cmd->add_option("--baseline", eval.baseline_path,
                       "Recorded summaries: exit 3 when accuracy regressed");

  pedonav::server::HealthcheckOptions health;
  CLI::App* health_cmd = app.add_subcommand(
      "healthcheck", "Exit 0 when the server answers its readiness check (for HEALTHCHECK)");
  health_cmd->add_option("--url", health.url,
                         "Default: http://127.0.0.1:$PEDONAV_PORT/readyz (https with "
                         "PEDONAV_TLS_CERT)");
  health_cmd->add_option("--timeout", health.timeout_s, "Seconds to connect, and to answer")
      ->check(CLI::Range(1, 300));
  health_cmd->add_flag("--insecure", health.insecure, "https: skip certificate verification");

  CLI11_PARSE(app, argc, argv);
  if (*process_cmd) return pedonav::server::run_process(process, std::cout, std::cerr);
  if (*simulate_cmd) return pedonav::server::run_simulate(simulate, std::cout, std::cerr);
  if (*eval_cmd) return pedonav::server::run_eval(eval, std::cout, std::cerr);
  if (*health_cmd) {
    const auto env = [](const std::string& name) -> std::optional<std::string> {
      const char* value = std::getenv(name.c_str());
      return value != nullptr ? std::optional<std::string>(value) : std::nullopt;
    };
    return pedonav::server::run_healthcheck(health, env, std::cout, std::cerr);
  }
  return 2;
}
