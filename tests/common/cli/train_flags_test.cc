// TrainOptions::OptionValues (the checkpoint's options map, built without CLI11) against
// the flags AddTrainOptions defines: the same names, the same values.
#include "common/cli/train_flags.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <map>
#include <sstream>
#include <string>

#include "common/cli/cli.h"

namespace taxirl {
namespace {

// `key -> value` of the config-file text CLI11 writes, quotes removed.
std::map<std::string, std::string> ParseConfigText(const std::string& text) {
  std::map<std::string, std::string> values;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    const size_t equals = line.find('=');
    if (line.empty() || line[0] == '#' || equals == std::string::npos) continue;
    std::string value = line.substr(equals + 1);
    if (value.size() >= 2 && value.front() == '"' && value.back() == '"') {
      value = value.substr(1, value.size() - 2);
    }
    values[line.substr(0, equals)] = value;
  }
  return values;
}

// Equal as text, or as numbers within a relative 1e-6 (CLI11 prints 6 significant digits,
// OptionValues the shortest exact form).
bool SameValue(const std::string& a, const std::string& b) {
  if (a == b) return true;
  char* end_a = nullptr;
  char* end_b = nullptr;
  const double x = std::strtod(a.c_str(), &end_a);
  const double y = std::strtod(b.c_str(), &end_b);
  if (a.empty() || b.empty() || *end_a != '\0' || *end_b != '\0') return false;
  return std::abs(x - y) <= 1e-6 * std::max(std::abs(x), std::abs(y));
}

void ExpectSameAsTheFlags(const TrainOptions& options) {
  TrainOptions bound = options;
  CLI::App app;
  AddTrainOptions(&app, &bound);
  const std::map<std::string, std::string> flags = ParseConfigText(cli::EffectiveOptions(app));
  const std::map<std::string, std::string> values = options.OptionValues();
  for (const auto& [name, value] : flags) {
    ASSERT_TRUE(values.contains(name)) << "OptionValues() lacks --" << name;
    EXPECT_TRUE(SameValue(values.at(name), value))
        << "--" << name << ": OptionValues() says '" << values.at(name) << "', the flag '" << value
        << "'";
  }
  for (const auto& [name, value] : values) {
    EXPECT_TRUE(flags.contains(name)) << "OptionValues() has '" << name << "', no flag does";
  }
}

TEST(TrainFlagsTest, OptionValuesMatchTheFlagsForTheDefaults) { ExpectSameAsTheFlags({}); }

TEST(TrainFlagsTest, OptionValuesMatchTheFlagsForOtherValues) {
  TrainOptions options;
  options.algorithm = Algorithm::kVpg;
  options.game.game = Game::kClassic;
  options.gamma = 0.9;
  options.seed = 77;
  options.hidden = {16, 4};
  options.activation = Activation::kTanh;
  options.optimizer = OptimizerKind::kAdam;
  options.learning_rate = 3e-4;
  options.masking = Masking::kOff;
  options.checkpoint = "/tmp/x.ckpt";
  ExpectSameAsTheFlags(options);
}

}  // namespace
}  // namespace taxirl
