// JSON text never throws on bytes that are not UTF-8, and the form a page embeds in a
// <script> holds no sequence the HTML parser acts on yet parses to the same value.
#include "common/base/json_text.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

namespace taxirl {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

constexpr char kHostileName[] = "x<!--<script>alert(1)</script>";

TEST(JsonText, WritesInvalidUtf8AsTheReplacementCharacterInsteadOfThrowing) {
  const nlohmann::json json = {{"run_dir", "runs/bad\xFF"}};
  ASSERT_THROW((void)json.dump(), nlohmann::json::type_error) << "the premise: plain dump throws";
  std::string text;
  ASSERT_NO_THROW(text = JsonText(json));
  EXPECT_EQ(text, "{\"run_dir\":\"runs/bad\xEF\xBF\xBD\"}");
  const nlohmann::ordered_json ordered = {{"id", "\xC3"}};
  EXPECT_EQ(JsonText(ordered), "{\"id\":\"\xEF\xBF\xBD\"}");
}

TEST(JsonText, IndentsWhenAsked) {
  EXPECT_EQ(JsonText(nlohmann::json{{"a", 1}}, 2), "{\n  \"a\": 1\n}");
}

TEST(ScriptJsonText, HoldsNoTagCommentOrLineSeparatorAndParsesToTheSameValue) {
  const nlohmann::json json = {{"name", kHostileName},
                               {"more", {"a&b", "1 > 0", "\xE2\x80\xA8\xE2\x80\xA9", "<\\/"}}};
  const std::string text = ScriptJsonText(json);
  for (const char* unsafe : {"<", ">", "&", "\xE2\x80\xA8", "\xE2\x80\xA9"}) {
    EXPECT_THAT(text, Not(HasSubstr(unsafe))) << text;
  }
  EXPECT_EQ(nlohmann::json::parse(text), json) << text;
}

TEST(ScriptJsonText, LeavesTextWithoutThoseCharactersAlone) {
  const nlohmann::json json = {{"gap", 0.5}, {"name", "seed1/caf\xC3\xA9"}, {"band", nullptr}};
  EXPECT_EQ(ScriptJsonText(json), JsonText(json));
}

}  // namespace
}  // namespace taxirl
