// IsValidUtf8 held to nlohmann's own check (the one whose exception aborted programs) over
// random byte strings, and to RFC 3629's examples; PrintableExcerpt escapes every byte a
// terminal or a JSON writer could choke on.
#include "common/base/text.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/base/random.h"

namespace taxirl {
namespace {

// The reference: nlohmann's strict dump throws type_error 316 on invalid UTF-8.
bool NlohmannAccepts(const std::string& text) {
  try {
    (void)nlohmann::json(text).dump();
    return true;
  } catch (const nlohmann::json::type_error&) {
    return false;
  }
}

TEST(IsValidUtf8, AcceptsAsciiAndEveryWellFormedLength) {
  EXPECT_TRUE(IsValidUtf8(""));
  EXPECT_TRUE(IsValidUtf8("runs/seed1"));
  EXPECT_TRUE(IsValidUtf8("caf\xC3\xA9"));           // U+00E9
  EXPECT_TRUE(IsValidUtf8("\xE2\x80\xA8"));          // U+2028
  EXPECT_TRUE(IsValidUtf8("\xEF\xBF\xBD"));          // U+FFFD
  EXPECT_TRUE(IsValidUtf8("\xF0\x9F\x9A\x95"));      // U+1F695, a taxi
  EXPECT_TRUE(IsValidUtf8("\xF4\x8F\xBF\xBF"));      // U+10FFFF, the last code point
  EXPECT_TRUE(IsValidUtf8(std::string("a\0b", 3)));  // NUL is a character
}

TEST(IsValidUtf8, RefusesStrayTruncatedOverlongSurrogateAndTooLarge) {
  for (const std::string bad : {
           "runs/bad\xFF",      // never in UTF-8
           "\x80",              // a continuation byte alone
           "\xC3",              // a two-byte sequence cut short
           "\xE2\x80",          // a three-byte sequence cut short
           "\xC0\x80",          // overlong NUL
           "\xC1\xBF",          // overlong
           "\xE0\x9F\xBF",      // overlong three-byte
           "\xF0\x8F\xBF\xBF",  // overlong four-byte
           "\xED\xA0\x80",      // U+D800, a surrogate
           "\xF4\x90\x80\x80",  // U+110000
           "\xF5\x80\x80\x80",  // no such lead byte
           "\xC3\x28",          // a lead byte followed by ASCII
       }) {
    EXPECT_FALSE(IsValidUtf8(bad)) << PrintableExcerpt(bad);
  }
}

TEST(IsValidUtf8, AgreesWithNlohmannOnRandomBytes) {
  Rng rng(25);
  // Pieces: well-formed characters at the edges of each length's range, and single bytes
  // from the ranges that matter (ASCII, continuations, every kind of lead byte).
  const std::vector<std::string> characters = {"a",
                                               "\x7F",
                                               "\xC2\x80",
                                               "\xDF\xBF",
                                               "\xE0\xA0\x80",
                                               "\xED\x9F\xBF",
                                               "\xEE\x80\x80",
                                               "\xEF\xBF\xBF",
                                               "\xF0\x90\x80\x80",
                                               "\xF4\x8F\xBF\xBF"};
  const std::string bytes =
      "a\x80\x8F\x90\x9F\xA0\xBF\xC0\xC1\xC2\xDF\xE0\xE1\xEC\xED\xEE\xEF\xF0\xF1\xF3\xF4\xF5\xFF";
  int valid = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    std::string text;
    for (uint32_t piece = 0, pieces = 1 + rng.UniformInt(4); piece < pieces; ++piece) {
      if (rng.UniformInt(4) != 0) {
        text += characters[rng.UniformInt(static_cast<uint32_t>(characters.size()))];
      } else {
        text += bytes[rng.UniformInt(static_cast<uint32_t>(bytes.size()))];
      }
    }
    const bool expected = NlohmannAccepts(text);
    ASSERT_EQ(IsValidUtf8(text), expected) << PrintableExcerpt(text);
    valid += expected;
  }
  EXPECT_GT(valid, 5000) << "the draw must exercise valid text";
  EXPECT_LT(valid, 15000) << "and invalid text";
}

TEST(PrintableExcerpt, EscapesEveryByteOutsidePrintableAscii) {
  EXPECT_EQ(PrintableExcerpt("runs/bad\xFF"), "runs/bad\\xFF");
  EXPECT_EQ(PrintableExcerpt("a\tb\x1B[2J"), "a\\x09b\\x1B[2J");
  EXPECT_EQ(PrintableExcerpt("caf\xC3\xA9"), "caf\\xC3\\xA9");
}

TEST(PrintableExcerpt, CutsAtTheLimitUnlessToldToShowTheWholeText) {
  const std::string long_name(100, 'r');
  EXPECT_EQ(PrintableExcerpt(long_name), std::string(60, 'r') + "...");
  EXPECT_EQ(PrintableExcerpt(long_name, kWholeText), long_name);
}

}  // namespace
}  // namespace taxirl
