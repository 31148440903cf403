// The course note's pictures from `taxi solve`: value iteration sweep by sweep, a run
// stopped at --max-iterations that reports V_k, and the Q table. The real binary, as a
// user runs it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/testing/program.h"

namespace {

using ::testing::HasSubstr;
using ::testing::Not;

using ::taxirl::testutil::kTaxiBinary;
using ::taxirl::testutil::ProgramResult;
using ::taxirl::testutil::RunProgram;

// V and Q come from the same sweeps but through different sums (a sweep's max against the
// backup of the report), and the greedy action is any within the tie tolerance of the best
// (1e-9 relative, values up to 20): 1e-7 covers both and still catches a wrong action (Q
// values of different actions differ by at least 0.01 here) or a shifted state.
constexpr double kValueTolerance = 1e-7;

class CliSolvePicturesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern =
        (std::filesystem::temp_directory_path() / "taxi-solve-pictures-XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    folder_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(folder_); }

  ProgramResult Solve(const std::vector<std::string>& args) {
    std::vector<std::string> argv = {kTaxiBinary, "solve", "--quiet"};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunProgram(argv);
  }

  // The rows of a CSV file after its header, split at commas.
  static std::vector<std::vector<std::string>> ReadRows(const std::filesystem::path& path,
                                                        std::string* header) {
    std::ifstream in(path);
    std::getline(in, *header);
    std::vector<std::vector<std::string>> rows;
    std::string line;
    while (std::getline(in, line)) {
      std::vector<std::string> fields;
      std::stringstream stream(line);
      std::string field;
      while (std::getline(stream, field, ',')) fields.push_back(field);
      rows.push_back(fields);
    }
    return rows;
  }

  std::filesystem::path folder_;
};

TEST_F(CliSolvePicturesTest, ShowSweepsRecordsVkOfEverySweepOfTheChosenSituation) {
  const ProgramResult r = Solve({"--algo", "value-iteration", "--game", "classic", "--show-sweeps",
                                 "--show-passenger", "taxi", "--show-destination", "Y", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json json = nlohmann::json::parse(r.out);
  ASSERT_TRUE(json.contains("sweeps_shown")) << r.out;
  const auto& sweeps = json["sweeps_shown"];
  ASSERT_EQ(sweeps.size(), json["iterations"].get<size_t>());
  EXPECT_EQ(json["situation"]["passenger"], 4);
  EXPECT_EQ(json["situation"]["destination"], 2);
  for (size_t k = 0; k < sweeps.size(); ++k) {
    EXPECT_EQ(sweeps[k]["sweep"], k + 1);
    ASSERT_EQ(sweeps[k]["values"].size(), 25u);
    ASSERT_EQ(sweeps[k]["actions"].size(), 25u);
  }
  // V_1 = the best one-step reward: the dropoff on Y (row 4, col 0) earns 20, every other
  // cell a step (-1); after one sweep only Y knows where to go.
  const auto& first = sweeps[0]["values"];
  EXPECT_NEAR(first[4 * 5 + 0].get<double>(), 20.0, 1e-12);
  EXPECT_NEAR(first[0].get<double>(), -1.0, 1e-12);
  EXPECT_EQ(sweeps[0]["actions"][4 * 5 + 0], 5);  // dropoff
  // The greedy policy changes with the sweeps: R (0,0) learns to head south only once the
  // delivery's value has travelled up to it.
  const auto& last = sweeps.back();
  EXPECT_NE(sweeps[0]["actions"], last["actions"]);
  EXPECT_EQ(last["actions"][0], 0);  // south from R towards Y
  // The values move from sweep to sweep, and no more at the end (classic is deterministic:
  // value iteration reaches V* exactly).
  EXPECT_NE(sweeps[0]["values"], sweeps[1]["values"]);
  for (int cell = 0; cell < 25; ++cell) {
    EXPECT_NEAR(last["values"][cell].get<double>(),
                sweeps[sweeps.size() - 2]["values"][cell].get<double>(), 1e-9);
  }
}

TEST_F(CliSolvePicturesTest, ShowSweepsDrawsTheGridAfterEachSweepThatChangesIt) {
  const ProgramResult r = Solve({"--algo", "value-iteration", "--game", "classic", "--show-sweeps",
                                 "--show-passenger", "taxi", "--show-destination", "Y"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out,
              HasSubstr("Value iteration sweep by sweep. The passenger in the taxi, bound for Y"));
  EXPECT_THAT(r.out, HasSubstr("After sweep 1:\n"));
  EXPECT_THAT(r.out, HasSubstr("After sweep 2:\n"));
  // Sweep 1 on the Y row: the dropoff worth 20.
  EXPECT_THAT(r.out, HasSubstr("|  20.00|"));
}

TEST_F(CliSolvePicturesTest, ShowSweepsNeedsValueIteration) {
  const ProgramResult r = Solve({"--algo", "policy-iteration", "--show-sweeps"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err,
              HasSubstr("--show-sweeps: required --algo value-iteration, got policy-iteration"));
}

TEST_F(CliSolvePicturesTest, MaxIterationsReportsVkAsNotConvergedAndSucceeds) {
  const std::filesystem::path csv = folder_ / "v3.csv";
  ProgramResult r = Solve({"--algo", "value-iteration", "--game", "classic", "--max-iterations",
                           "3", "--json", "--out", csv.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  nlohmann::json json = nlohmann::json::parse(r.out);
  EXPECT_EQ(json["iterations"], 3);
  EXPECT_EQ(json["converged"], false);
  // V_3 of the situation drawn sweep by sweep is the one written to the CSV.
  r = Solve({"--algo", "value-iteration", "--game", "classic", "--max-iterations", "3",
             "--show-sweeps", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json sweeps = nlohmann::json::parse(r.out)["sweeps_shown"];
  ASSERT_EQ(sweeps.size(), 3u);
  std::string header;
  const auto rows = ReadRows(csv, &header);
  ASSERT_EQ(rows.size(), 500u);
  // The default situation: passenger at R (0) bound for G (1); the taxi at (2, 3).
  const int state = ((2 * 5 + 3) * 5 + 0) * 4 + 1;
  EXPECT_NEAR(std::stod(rows[state][6]), sweeps[2]["values"][2 * 5 + 3].get<double>(), 1e-12);

  r = Solve({"--algo", "value-iteration", "--game", "classic", "--max-iterations", "3"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("converged             no: stopped at --max-iterations 3"));

  // Without a cap the run converges and says so.
  r = Solve({"--algo", "value-iteration", "--game", "classic", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  json = nlohmann::json::parse(r.out);
  EXPECT_EQ(json["converged"], true);
  r = Solve({"--algo", "value-iteration", "--game", "classic"});
  EXPECT_THAT(r.out, Not(HasSubstr("converged             no")));
}

TEST_F(CliSolvePicturesTest, OutQListsSixQValuesPerStateWhoseMaxIsTheValue) {
  for (const char* algo : {"value-iteration", "q-learning"}) {
    SCOPED_TRACE(algo);
    const std::filesystem::path v = folder_ / "v.csv";
    const std::filesystem::path q = folder_ / "q.csv";
    const ProgramResult r =
        Solve({"--algo", algo, "--game", "classic", "--out", v.string(), "--out-q", q.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::string v_header, q_header;
    const auto values = ReadRows(v, &v_header);
    const auto qs = ReadRows(q, &q_header);
    EXPECT_EQ(q_header,
              "state,row,col,passenger,destination,delivered,q_south,q_north,q_east,q_west,"
              "q_pickup,q_dropoff");
    ASSERT_EQ(qs.size(), 500u);
    ASSERT_EQ(values.size(), 500u);
    for (size_t s = 0; s < qs.size(); ++s) {
      ASSERT_EQ(qs[s].size(), 12u) << "state " << s;
      // The decoded fields are those of the state table.
      for (int field = 0; field < 6; ++field) EXPECT_EQ(qs[s][field], values[s][field]);
      double best = -1e300;
      for (int a = 0; a < 6; ++a) best = std::max(best, std::stod(qs[s][6 + a]));
      EXPECT_NEAR(best, std::stod(values[s][6]), kValueTolerance) << "state " << s;
      const int action = std::stoi(values[s][7]);
      EXPECT_NEAR(std::stod(qs[s][6 + action]), best, kValueTolerance) << "state " << s;
    }
  }
}

TEST_F(CliSolvePicturesTest, UnwritableOutQIsAFailureNamingTheOption) {
  const ProgramResult r = Solve({"--algo", "value-iteration", "--game", "classic", "--out-q",
                                 (folder_ / "missing" / "q.csv").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("--out-q: required a writable file"));
}

}  // namespace
