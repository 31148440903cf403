// The tabular CSV files of `taxi solve` (SPEC 7): a policy read back as one action per
// state, the state table (`--out`) and the Q table (`--out-q`).
//
// A policy file has one action per state, taken from the columns named `state` and
// `action` of a header line (so a `--out` file reads back), or from the first two columns
// of a file without header. Messages name the file and the line, and what was wanted.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/game/taxi_world.h"

namespace taxirl {

// The header of the state table: state, its decoded fields, value and action.
inline constexpr char kStateTableHeader[] =
    "state,row,col,passenger,destination,delivered,value,action";
// The header of the Q table: state, its decoded fields, then Q of each action.
inline constexpr char kQTableHeader[] =
    "state,row,col,passenger,destination,delivered,q_south,q_north,q_east,q_west,q_pickup,"
    "q_dropoff";

// One action in [0, 5] for each of `num_states` states. InvalidArgument on a missing,
// unreadable or malformed file ("PATH, line 3: required an action in [0, 5], got 'seven'").
Result<std::vector<int>> ReadPolicyCsv(const std::string& path, int num_states);

// The actions and, when the header has a `value` column (a `--out` file), the values.
struct PolicyTable {
  std::vector<int> actions;
  std::vector<double> values;  // empty without a value column
};
Result<PolicyTable> ReadPolicyTable(const std::string& path, int num_states);

// A policy file of either game, which its number of data lines tells (500: classic, 1500:
// three passengers). InvalidArgument for another count ("PATH: required one row per state
// of a game (500: classic, 1500: three), got 7") and as ReadPolicyTable.
struct GamePolicyTable {
  Game game = Game::kClassic;
  PolicyTable table;
};
Result<GamePolicyTable> ReadGamePolicyTable(const std::string& path);

// `values` and `policy` have one entry per state. IoError when the file cannot be written.
Status WriteStateTableCsv(const std::string& path, std::span<const double> values,
                          std::span<const int> policy);
// `q`: row-major num_states x kNumActions.
Status WriteQTableCsv(const std::string& path, std::span<const double> q);

}  // namespace taxirl
