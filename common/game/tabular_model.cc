#include "common/game/tabular_model.h"

#include <charconv>
#include <cstdio>

namespace taxirl {

TabularModel TabularModel::Build(const GameConfig& config) {
  TabularModel model;
  model.config = config;
  model.num_states = config.num_states();
  model.first_outcome.reserve(model.num_states * kNumActions + 1);
  model.action_mask.reserve(model.num_states);
  OutcomeList outcomes;
  for (int state = 0; state < model.num_states; ++state) {
    model.action_mask.push_back(ComputeActionMask(DecodeState(state)));
    for (int action = 0; action < kNumActions; ++action) {
      model.first_outcome.push_back(static_cast<int32_t>(model.next_state.size()));
      ListOutcomes(config, state, action, &outcomes);
      for (const Outcome& o : outcomes) {
        model.next_state.push_back(o.next_state);
        model.probability.push_back(o.probability);
        model.reward.push_back(o.reward);
        model.terminal.push_back(o.terminal ? 1 : 0);
      }
    }
  }
  model.first_outcome.push_back(static_cast<int32_t>(model.next_state.size()));

  model.start_probability.assign(model.num_states, 0.0);
  for (int i = 0; i < kNumStartStates; ++i) {
    model.start_probability[StartState(i)] = 1.0 / kNumStartStates;
  }
  return model;
}

namespace {

// The shortest text that reads back as exactly `value`.
std::string_view ShortestDecimal(double value, char (&buffer)[32]) {
  const auto [end, error] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string_view(buffer, end - buffer);
}

}  // namespace

void WriteModel(const TabularModel& model, ModelFormat format, std::ostream& out) {
  char probability[32];
  char reward[32];
  if (format == ModelFormat::kCsv) {
    out << "state,action,probability,next_state,reward,terminal\n";
  } else {
    out << "{\"game\":\"" << GameName(model.config.game)
        << "\",\"rainy\":" << (model.config.rainy() ? "true" : "false")
        << ",\"num_states\":" << model.num_states << ",\"num_actions\":" << kNumActions
        << ",\"columns\":[\"state\",\"action\",\"probability\",\"next_state\",\"reward\","
           "\"terminal\"],\"transitions\":[";
  }
  bool first = true;
  for (int state = 0; state < model.num_states; ++state) {
    for (int action = 0; action < kNumActions; ++action) {
      for (int i = model.begin(state, action); i < model.end(state, action); ++i) {
        const std::string_view p = ShortestDecimal(model.probability[i], probability);
        const std::string_view r = ShortestDecimal(model.reward[i], reward);
        if (format == ModelFormat::kCsv) {
          out << state << ',' << action << ',' << p << ',' << model.next_state[i] << ',' << r << ','
              << int{model.terminal[i]} << '\n';
        } else {
          out << (first ? "[" : ",[") << state << ',' << action << ',' << p << ','
              << model.next_state[i] << ',' << r << ',' << (model.terminal[i] ? "true" : "false")
              << ']';
        }
        first = false;
      }
    }
  }
  if (format == ModelFormat::kJson) out << "]}\n";
}

}  // namespace taxirl
