// Prints the C++ simulator's trajectory, for python/tests/test_trajectories.py:
//   taxirl_trajectory_reference GAME MOVE_SUCCESS_PROBABILITY SEED [--frames] < actions
// Plays the actions read from stdin (whitespace-separated integers in [0, 6)) from
// Reset(SEED), calling Reset() (the stream going on) after every episode end, as a Gymnasium
// program does. One line per reset, "reset STATE MASK", and per step,
// "step STATE REWARD TERMINATED TRUNCATED MASK", the mask as its bits in action order. With
// --frames, each line is followed by the plain frame of the terminal renderer and a line
// "end", the frame counting steps, last action and return as `taxi play` does.
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <string>

#include "common/game/render.h"
#include "common/game/taxi_world.h"

namespace {

std::string MaskBits(taxirl::ActionMask mask) {
  std::string bits;
  for (int a = 0; a < taxirl::kNumActions; ++a) bits += mask.allows(a) ? '1' : '0';
  return bits;
}

}  // namespace

int main(int argc, char** argv) {
  const bool frames = argc == 5 && std::string(argv[4]) == "--frames";
  if (argc != 4 && !frames) {
    std::cerr << "usage: " << argv[0]
              << " classic|three MOVE_SUCCESS_PROBABILITY SEED [--frames] < actions\n";
    return 2;
  }
  taxirl::GameConfig config;
  const std::string game = argv[1];
  if (game != "classic" && game != "three") {
    std::cerr << argv[0] << ": required game classic or three, got " << game << "\n";
    return 2;
  }
  config.game = game == "classic" ? taxirl::Game::kClassic : taxirl::Game::kThreePassengers;
  config.move_success_probability = std::stod(argv[2]);
  if (taxirl::Status status = config.Validate(); !status.ok()) {
    std::cerr << argv[0] << ": " << status.message() << "\n";
    return 2;
  }
  taxirl::TaxiWorld world(config);
  taxirl::FrameInfo frame;
  const auto print_frame = [&] {
    if (frames) {
      std::printf("%send\n",
                  taxirl::RenderFrame(config.game, world.state(), frame, taxirl::ColorMode::kPlain)
                      .c_str());
    }
  };
  taxirl::Observation obs = world.Reset(std::stoull(argv[3]));
  std::printf("reset %d %s\n", obs.state, MaskBits(obs.action_mask).c_str());
  print_frame();
  int action;
  while (std::cin >> action) {
    if (action < 0 || action >= taxirl::kNumActions) {
      std::cerr << argv[0] << ": required actions in [0, 6), got " << action << "\n";
      return 2;
    }
    const taxirl::StepResult step = world.Step(action);
    std::printf("step %d %.17g %d %d %s\n", step.state, step.reward, step.terminated ? 1 : 0,
                step.truncated ? 1 : 0, MaskBits(step.action_mask).c_str());
    frame = {frame.steps + 1, action, step.reward, frame.total_return + step.reward};
    print_frame();
    if (step.terminated || step.truncated) {
      obs = world.Reset();
      std::printf("reset %d %s\n", obs.state, MaskBits(obs.action_mask).c_str());
      frame = taxirl::FrameInfo{};
      print_frame();
    }
  }
  return 0;
}
