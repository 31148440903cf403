// A terminal picture of one Taxi World state, for `taxi play` and `taxi watch`.
//
// The map is Gymnasium's, each cell three characters wide so that the cell itself can be
// marked in plain text:
//   [R]  the taxi, empty           {R}  the taxi with the passenger aboard
//   *R*  the waiting passenger     (G)  the destination
// The taxi's brackets win when it shares a cell; the status lines below the map always
// say where the passenger and the destination are. In colour (ColorMode::kAnsi) the same
// text is painted as Gymnasium paints it: the taxi on yellow when empty and on green when
// full, the passenger bold blue, the destination magenta. Without the escape codes the
// coloured frame is exactly the plain one.
//
// Pure functions of their arguments; thread-safe.
#pragma once

#include <cstdio>
#include <string>

#include "common/game/taxi_world.h"

namespace taxirl {

enum class ColorMode { kPlain, kAnsi };

// kPlain when NO_COLOR is set to a non-empty value (no-color.org), TERM is "dumb" or
// `stream` is not a terminal; kAnsi otherwise.
ColorMode DetectColorMode(FILE* stream);

// What the frame says besides the map.
struct FrameInfo {
  int steps = 0;            // steps taken in this episode
  int last_action = -1;     // the action that led here; -1 before the first step
  double last_reward = 0;   // its reward
  double total_return = 0;  // undiscounted sum of this episode's rewards
};

// The map (7 lines) followed by the status lines, each ending in '\n'.
std::string RenderFrame(Game game, int state, const FrameInfo& info, ColorMode mode);

// The map alone (7 lines, each ending in '\n').
std::string RenderMap(int state, ColorMode mode);

}  // namespace taxirl
