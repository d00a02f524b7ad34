#include "eval/manifest.h"

#include <gtest/gtest.h>

#include <string>

#include "formats/field_error.h"
#include "formats/import_error.h"
#include "tests/formats/test_files.h"

namespace pedonav::eval {
namespace {

using formats::testing::contains;
using nlohmann::json;

json valid() {
  return json::parse(R"({
    "version": 1,
    "about": "anything",
    "recordings": [
      {"id": "oxford/user1_hand", "format": "csv",
       "files": {"accelerometer": "oxford/hand.csv", "gyroscope": "/abs/gyro.csv"},
       "options": {"columns": "t,x,y,z,_,_,_", "gyroscope_columns": "t,x,y,z", "time_unit": "ns",
                   "skip_lines": 1},
       "placement": "hand", "device": "Samsung", "licence": "CC BY 4.0",
       "truth": {"steps": 326, "distance_m": 250.5,
                 "reference_positions": [{"t_s": 11.152, "x_m": 0, "y_m": 0},
                                         {"t_s": 20.349, "x_m": -0.095, "y_m": 13.716}]}},
      {"id": "ipin2023/T01", "format": "ipin", "files": {"log": "ipin/T01.txt"}, "options": {},
       "truth": {"walk_start_s": 61.4, "walk_end_s": 225.5, "landmarks": 14,
                 "reference_positions": "POSI lines"}},
      {"id": "sensorlogger/walk", "format": "sensorlogger", "files": {"dir": "sl/walk"}},
      {"id": "phyphox/walk", "format": "phyphox", "files": {"file": "p/raw.csv"}}
    ]})");
}

std::string field_error(const json& document) {
  try {
    parse_manifest(document, "/data");
  } catch (const formats::FieldError& error) {
    return error.what();
  }
  ADD_FAILURE() << "expected a FieldError for " << document.dump();
  return "";
}

TEST(ManifestTest, ParsesRecordingsAndResolvesPathsAgainstTheManifestFolder) {
  const Manifest manifest = parse_manifest(valid(), "/data");
  ASSERT_EQ(manifest.recordings.size(), 4U);
  const ManifestRecording& oxford = manifest.recordings[0];
  EXPECT_EQ(oxford.id, "oxford/user1_hand");
  EXPECT_EQ(oxford.set, "oxford");
  EXPECT_EQ(oxford.pointer, "/recordings/0");
  EXPECT_EQ(oxford.request.format, formats::Format::kCsv);
  EXPECT_EQ(oxford.request.accelerometer, "/data/oxford/hand.csv");
  EXPECT_EQ(oxford.request.gyroscope, "/abs/gyro.csv");
  EXPECT_EQ(oxford.request.accelerometer_options.columns, "t,x,y,z,_,_,_");
  EXPECT_EQ(oxford.request.gyroscope_options.columns, "t,x,y,z");
  EXPECT_EQ(oxford.request.gyroscope_options.time_unit, formats::TimeUnit::kNanoseconds);
  EXPECT_EQ(oxford.request.accelerometer_options.skip_lines, 1U);
  EXPECT_EQ(oxford.placement, "hand");
  EXPECT_EQ(oxford.truth.steps, 326U);
  EXPECT_EQ(oxford.truth.distance_m, 250.5);
  ASSERT_EQ(oxford.truth.reference_positions.size(), 2U);
  EXPECT_EQ(oxford.truth.reference_positions[1].t_ns, 20'349'000'000);
  EXPECT_EQ(oxford.truth.reference_positions[1].position_m, Eigen::Vector2d(-0.095, 13.716));
  const ManifestRecording& ipin = manifest.recordings[1];
  EXPECT_EQ(ipin.request.input, "/data/ipin/T01.txt");
  EXPECT_EQ(ipin.truth.walk_start_s, 61.4);
  EXPECT_EQ(ipin.truth.reference_points, 14U);
  EXPECT_TRUE(ipin.truth.reference_positions.empty());  // described, held by the file
  EXPECT_EQ(ipin.placement, "unspecified");
  EXPECT_EQ(manifest.recordings[2].request.input, "/data/sl/walk");
  EXPECT_EQ(manifest.recordings[3].request.format, formats::Format::kPhyphox);
}

TEST(ManifestTest, NamesTheBadValueWithItsJsonPointer) {
  struct Case {
    std::string pointer;  // into valid()
    json value;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"/version", 2, "/version: expected 1"},
      {"/recordings", json::object(), "/recordings: required; expected an array"},
      {"/recordings/1/format", "gpx", "/recordings/1/format: unknown format 'gpx'"},
      {"/recordings/0/id", "", "/recordings/0/id: expected a non-empty string"},
      {"/recordings/1/id", "oxford/user1_hand", "/recordings/1/id: 'oxford/user1_hand' is already"},
      {"/recordings/0/files/log", "x.txt", "/recordings/0/files/log: not read by format csv"},
      {"/recordings/1/files", json::object(), "/recordings/1/files/log: required"},
      {"/recordings/0/files/accelerometer", 3,
       "/recordings/0/files/accelerometer: expected a path"},
      {"/recordings/0/options/time_unit", "min",
       "/recordings/0/options/time_unit: expected one of"},
      {"/recordings/0/options/skip_lines", -1, "/recordings/0/options/skip_lines: expected a non"},
      {"/recordings/0/options/delimiter", ";", "/recordings/0/options/delimiter: unknown option"},
      {"/recordings/1/options/columns", "t,x,y,z", "/recordings/1/options/columns: options apply"},
      {"/recordings/0/truth/steps", 12.5, "/recordings/0/truth/steps: expected a non-negative int"},
      {"/recordings/0/truth/distance_m", 0, "/recordings/0/truth/distance_m: expected a positive"},
      {"/recordings/1/truth/walk_end_s", 10,
       "/recordings/1/truth/walk_end_s: expected a time after"},
      {"/recordings/3/files/dir", "p", "/recordings/3/files: expected exactly one of dir"},
      {"/recordings/2", "walk", "/recordings/2: expected an object"},
      {"/recordings/0/truth/reference_positions", 3,
       "/recordings/0/truth/reference_positions: expected a list of {t_s, x_m, y_m}"},
      {"/recordings/0/truth/reference_positions/1/y_m", "13.7",
       "/recordings/0/truth/reference_positions/1/y_m: required; expected a number"},
      {"/recordings/0/truth/reference_positions/1/t_s", 11.0,
       "/recordings/0/truth/reference_positions/1/t_s: expected a time at or after"},
      {"/recordings/0/truth/reference_positions/0/t_s", 1e12,
       "/recordings/0/truth/reference_positions/0/t_s: expected a time within"},
  };
  for (const Case& c : cases) {
    json document = valid();
    document[json::json_pointer(c.pointer)] = c.value;
    EXPECT_TRUE(contains(field_error(document), c.expected)) << c.pointer;
  }
  json document = valid();
  document["recordings"][0].erase("files");
  EXPECT_TRUE(contains(field_error(document), "/recordings/0/files: required"));
}

TEST(ManifestTest, ReadsAFileAndNamesItInErrors) {
  const auto dir = formats::testing::test_dir();
  const std::string path = formats::testing::write_file(dir / "manifest.json", valid().dump());
  const Manifest manifest = read_manifest(path);
  EXPECT_EQ(manifest.recordings[0].request.accelerometer, (dir / "oxford/hand.csv").string());

  const std::string broken =
      formats::testing::write_file(dir / "broken.json", "{\n \"version\": 1,\n ]");
  try {
    read_manifest(broken);
    FAIL() << "expected an ImportError";
  } catch (const formats::ImportError& error) {
    EXPECT_EQ(error.file(), broken);
    EXPECT_EQ(error.line(), 3U);
    EXPECT_TRUE(contains(error.reason(), "not JSON"));
  }
  const std::string bad = formats::testing::write_file(dir / "bad.json", R"({"version": 1})");
  try {
    read_manifest(bad);
    FAIL() << "expected an ImportError";
  } catch (const formats::ImportError& error) {
    EXPECT_STREQ(error.what(),
                 (bad + ": /recordings: required; expected an array of recordings").c_str());
  }
  EXPECT_THROW(read_manifest((dir / "missing.json").string()), formats::ImportError);
}

// The truth fields are eval/manifest.schema.json's: one the schema does not list is reported with
// its pointer, not silently ignored; the ones it lists (also those eval does not use) are not.
TEST(ManifestTest, WarnsOfTruthFieldsTheSchemaDoesNotList) {
  EXPECT_TRUE(parse_manifest(valid(), "/data").warnings.empty());
  json document = valid();
  document["recordings"][0]["truth"]["step_count"] = 326;
  document["recordings"][1]["truth"]["attitude"] = "mocap.mat";
  const Manifest manifest = parse_manifest(document, "/data");
  ASSERT_EQ(manifest.warnings.size(), 1u);
  EXPECT_TRUE(contains(manifest.warnings[0], "/recordings/0/truth/step_count: not a truth field"))
      << manifest.warnings[0];
  EXPECT_TRUE(contains(manifest.warnings[0], "walk_start_s")) << manifest.warnings[0];
}

// The fixtures tests/openapi/validate_manifest.mjs checks against the schema (ctest
// manifest_schema) read the same way here: the good one without a word, the bad ones refused or
// warned about at the same place.
TEST(ManifestTest, AgreesWithTheSchemaOnItsFixtures) {
  const std::string dir = PEDONAV_MANIFEST_FIXTURES;
  const Manifest good = read_manifest(dir + "/good.json");
  EXPECT_EQ(good.recordings.size(), 3u);
  EXPECT_TRUE(good.warnings.empty());
  EXPECT_EQ(read_manifest(dir + "/unknown_truth_key.json").warnings.size(), 1u);
  try {
    read_manifest(dir + "/wrong_files.json");
    FAIL() << "an ilc entry with an accelerometer file was accepted";
  } catch (const formats::ImportError& error) {
    EXPECT_TRUE(contains(error.reason(), "/recordings/0/files/accelerometer")) << error.what();
  }
}

}  // namespace
}  // namespace pedonav::eval
