// Taxi World step speed: random-action steps per second, resets included, one
// thread, for each game; and in the same run the limit, a loop that only looks up a
// precomputed next-state/reward/done table (from TabularModel) with the same random
// streams. The target is set against the dry games' table loop; the rainy ones are given
// for comparison. items_per_second is environment steps per second.
//
//   build/bench/env_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "common/base/random.h"
#include "common/game/tabular_model.h"
#include "common/game/taxi_world.h"

namespace taxirl {
namespace {

// Steps per benchmark iteration, so that the framework's own per-iteration cost is noise.
constexpr int kStepsPerIteration = 1024;
constexpr uint64_t kWorldSeed = 1;
constexpr uint64_t kActionSeed = 2;

GameConfig Config(Game game, double move_success_probability) {
  GameConfig config;
  config.game = game;
  config.move_success_probability = move_success_probability;
  return config;
}

// The simulator: TaxiWorld::Step with uniformly random actions, Reset at episode end.
void Simulator(benchmark::State& state, Game game, double move_success_probability) {
  TaxiWorld world(Config(game, move_success_probability));
  world.Reset(kWorldSeed);
  Rng actions(kActionSeed);
  double total_reward = 0;
  int64_t episodes = 0;
  for (auto _ : state) {
    for (int i = 0; i < kStepsPerIteration; ++i) {
      const StepResult r = world.Step(static_cast<int>(actions.UniformInt(kNumActions)));
      total_reward += r.reward;
      if (r.terminated || r.truncated) {
        world.Reset();
        ++episodes;
      }
    }
    benchmark::DoNotOptimize(total_reward);
  }
  state.SetItemsProcessed(state.iterations() * kStepsPerIteration);
  state.counters["episodes"] = static_cast<double>(episodes);
}

// The limit: the same episodes driven by table look-ups instead of the rules. Each
// (state, action) has one flat entry (next state, reward, done); the few with chance (a
// respawn, a rainy move) are marked and sampled from the model's CSR lists.
void TableLoop(benchmark::State& state, Game game, double move_success_probability) {
  const TabularModel model = TabularModel::Build(Config(game, move_success_probability));
  enum Kind : uint8_t { kGoesOn, kEnds, kChance };
  std::vector<int32_t> next_state(model.num_states * kNumActions);
  std::vector<double> reward(next_state.size());
  std::vector<uint8_t> kind(next_state.size());
  for (int s = 0; s < model.num_states; ++s) {
    for (int a = 0; a < kNumActions; ++a) {
      const int i = model.begin(s, a);
      next_state[s * kNumActions + a] = model.next_state[i];
      reward[s * kNumActions + a] = model.reward[i];
      kind[s * kNumActions + a] =
          model.end(s, a) > i + 1 ? kChance : (model.terminal[i] ? kEnds : kGoesOn);
    }
  }
  const int time_limit = model.config.time_limit;
  Rng world(kWorldSeed);  // what TaxiWorld draws resets and chance from
  Rng actions(kActionSeed);
  int current = StartState(static_cast<int>(world.UniformInt(kNumStartStates)));
  int elapsed = 0;
  double total_reward = 0;
  int64_t episodes = 0;
  for (auto _ : state) {
    for (int i = 0; i < kStepsPerIteration; ++i) {
      const int index = current * kNumActions + static_cast<int>(actions.UniformInt(kNumActions));
      bool ends;
      if (kind[index] != kChance) [[likely]] {
        total_reward += reward[index];
        current = next_state[index];
        ends = kind[index] == kEnds;
      } else {
        const int begin = model.first_outcome[index];
        const int last = model.first_outcome[index + 1] - 1;
        int k = begin;
        for (double u = world.UniformDouble(); k < last && u >= model.probability[k]; ++k) {
          u -= model.probability[k];
        }
        total_reward += model.reward[k];
        current = model.next_state[k];
        ends = model.terminal[k] != 0;
      }
      if (ends || ++elapsed >= time_limit) {
        current = StartState(static_cast<int>(world.UniformInt(kNumStartStates)));
        elapsed = 0;
        ++episodes;
      }
    }
    benchmark::DoNotOptimize(total_reward);
  }
  state.SetItemsProcessed(state.iterations() * kStepsPerIteration);
  state.counters["episodes"] = static_cast<double>(episodes);
}

BENCHMARK_CAPTURE(Simulator, classic, Game::kClassic, 1.0);
BENCHMARK_CAPTURE(TableLoop, classic, Game::kClassic, 1.0);
BENCHMARK_CAPTURE(Simulator, three, Game::kThreePassengers, 1.0);
BENCHMARK_CAPTURE(TableLoop, three, Game::kThreePassengers, 1.0);
BENCHMARK_CAPTURE(Simulator, classic_rainy_0_8, Game::kClassic, 0.8);
BENCHMARK_CAPTURE(TableLoop, classic_rainy_0_8, Game::kClassic, 0.8);
BENCHMARK_CAPTURE(Simulator, three_rainy_0_8, Game::kThreePassengers, 0.8);
BENCHMARK_CAPTURE(TableLoop, three_rainy_0_8, Game::kThreePassengers, 0.8);

}  // namespace
}  // namespace taxirl

BENCHMARK_MAIN();
