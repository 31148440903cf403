// Reading a run's learning curve: a path the system refuses is an error naming it, not a
// std::filesystem exception past the Status. The page of curves: a run's name, whatever
// its bytes, cannot end the page's script early or hide the rest of it in a comment.

#include "learner/presentation/learning_curves.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace taxirl {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

int CountOf(const std::string& text, const std::string& what) {
  int count = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++count;
  return count;
}

// A run of `name` with two exact checks.
RunCurve CurveNamed(const std::string& name) {
  RunCurve curve;
  curve.name = name;
  for (double step : {1000.0, 2000.0}) {
    curve.env_steps.push_back(step);
    curve.seconds.push_back(step / 1000);
    for (auto* series : {&curve.gap, &curve.score, &curve.stochastic_score, &curve.steps_per_second,
                         &curve.policy_loss, &curve.value_loss, &curve.entropy}) {
      series->push_back(1.0);
    }
  }
  return curve;
}

// The text after `start` up to the next `end` in `page`.
std::string Between(const std::string& page, const std::string& start, const std::string& end) {
  const size_t from = page.find(start);
  if (from == std::string::npos) return "";
  const size_t to = page.find(end, from + start.size());
  return page.substr(from + start.size(), to - from - start.size());
}

TEST(ReadRunCurveTest, APathTheSystemCannotStatIsAnError) {
  const std::string too_long =
      (std::filesystem::temp_directory_path() / std::string(300, 'r')).string();
  const Result<RunCurve> curve = ReadRunCurve(too_long);
  ASSERT_FALSE(curve.ok());
  EXPECT_EQ(curve.status().code(), Status::Code::kIoError);
  EXPECT_THAT(curve.status().message(), HasSubstr("cannot read " + too_long));
}

TEST(CurvesHtmlTest, ARunNamedLikeMarkupStaysDataAndThePageKeepsItsScripts) {
  const std::string hostile = "x<!--<script>alert(1)</script>";
  const std::string plain_page = CurvesHtml({CurveNamed("seed1")}, "/* chart */", "t");
  const std::string page = CurvesHtml({CurveNamed(hostile)}, "/* chart */", "t");
  const std::string data = Between(page, "const RUNS = ", ";\nconst BAND = ");
  for (const char* markup : {"<!--", "<script", "</script", "<"}) {
    EXPECT_THAT(data, Not(HasSubstr(markup))) << data;
  }
  const nlohmann::json runs = nlohmann::json::parse(data);
  EXPECT_EQ(runs[0]["name"], hostile);
  for (const char* tag : {"<script", "</script", "<!--"}) {
    EXPECT_EQ(CountOf(page, tag), CountOf(plain_page, tag)) << tag;
  }
}

TEST(CurvesHtmlTest, ANameThatIsNotUtf8IsReplacedNotThrown) {
  std::string page;
  ASSERT_NO_THROW(page = CurvesHtml({CurveNamed("runs/bad\xFF")}, "", "t"));
  const nlohmann::json runs =
      nlohmann::json::parse(Between(page, "const RUNS = ", ";\nconst BAND = "));
  EXPECT_EQ(runs[0]["name"], "runs/bad\xEF\xBF\xBD");
}

}  // namespace
}  // namespace taxirl
