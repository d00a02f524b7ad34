#include "eval/baseline.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace pedonav::eval {
namespace {

RecordingResult result(const std::string& id, double steps_error_pct) {
  RecordingResult r;
  r.id = id;
  r.set = "s";
  r.steps_error_pct = steps_error_pct;
  return r;
}

EvalSummary summary_of(const std::vector<RecordingResult>& results) {
  std::vector<const RecordingResult*> all;
  for (const RecordingResult& r : results) all.push_back(&r);
  return summarize(all);
}

std::string joined(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  return text;
}

// Thirty recordings with small errors: one of them getting much worse moves neither the median nor
// the p90, but the gate fails on it (and on the max).
TEST(BaselineTest, OneRecordingGettingWorseFailsEvenWhenTheMediansDoNotMove) {
  std::vector<RecordingResult> before;
  for (int i = 0; i < 30; ++i) before.push_back(result("r" + std::to_string(i), 0.5 + 0.01 * i));
  const nlohmann::json recorded = baseline_entry(summary_of(before), before);
  EXPECT_TRUE(regressions(summary_of(before), before, recorded).empty());

  std::vector<RecordingResult> after = before;
  after[29].steps_error_pct = -9.0;  // the worst recording: |error| 0.79 % -> 9 %
  const std::vector<std::string> worse = regressions(summary_of(after), after, recorded);
  const std::string text = joined(worse);
  EXPECT_EQ(summary_of(after).steps_abs_error_pct.median,
            summary_of(before).steps_abs_error_pct.median);
  EXPECT_EQ(summary_of(after).steps_abs_error_pct.p90, summary_of(before).steps_abs_error_pct.p90);
  EXPECT_NE(text.find("recording r29: steps error 9.00 % > recorded 0.79 %"), std::string::npos)
      << text;
  EXPECT_NE(text.find("steps_abs_error_pct max 9.00 %"), std::string::npos) << text;

  std::vector<RecordingResult> within = before;
  within[3].steps_error_pct = 0.53 + 0.9;  // inside the tolerance of one percentage point
  EXPECT_EQ(joined(regressions(summary_of(within), within, recorded)).find("recording r3"),
            std::string::npos);
  within[3].steps_error_pct = 0.53 + 1.1;  // beyond it
  EXPECT_NE(joined(regressions(summary_of(within), within, recorded)).find("recording r3"),
            std::string::npos);
}

TEST(BaselineTest, AMissingOrFailingRecordingIsARegression) {
  const std::vector<RecordingResult> before = {result("a", 1.0), result("b", 2.0)};
  const nlohmann::json recorded = baseline_entry(summary_of(before), before);
  std::vector<RecordingResult> after = {result("a", 1.0)};
  std::string text = joined(regressions(summary_of(after), after, recorded));
  EXPECT_NE(text.find("recording b was not evaluated"), std::string::npos) << text;
  EXPECT_NE(text.find("measured on 1 recordings, recorded on 2"), std::string::npos) << text;

  after = before;
  after[1].error = "file missing";
  after[1].steps_error_pct.reset();
  text = joined(regressions(summary_of(after), after, recorded));
  EXPECT_NE(text.find("recording b failed: file missing"), std::string::npos) << text;
  EXPECT_NE(text.find("1 recordings failed, recorded 0"), std::string::npos) << text;
}

TEST(BaselineTest, ABaselineWithoutTheExpectedFieldsIsAnErrorNamingTheField) {
  const std::vector<RecordingResult> results = {result("a", 1.0)};
  const EvalSummary summary = summary_of(results);
  nlohmann::json recorded = baseline_entry(summary, results);
  recorded.erase("per_recording");
  try {
    regressions(summary, results, recorded);
    ADD_FAILURE() << "a baseline without per_recording was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/per_recording: missing"), std::string::npos);
  }
  recorded = baseline_entry(summary, results);
  recorded["steps_abs_error_pct"]["p90"] = "low";
  EXPECT_THROW(regressions(summary, results, recorded), std::invalid_argument);
  EXPECT_THROW(regressions(summary, results, nlohmann::json::array()), std::invalid_argument);
}

}  // namespace
}  // namespace pedonav::eval
