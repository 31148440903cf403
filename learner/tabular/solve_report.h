// The report of `taxi solve` (SPEC 7): human-readable with the grid of one situation, or
// one JSON object on one line.
#pragma once

#include <ostream>

#include "learner/tabular/tabular_solve.h"

namespace taxirl {

// The text report: what ran, how long, the exact score, then (with options.record_sweeps)
// V_k and the greedy actions after each sweep that changes the picture, and the grid of
// `shown` for the final values.
void WriteSolveText(const TabularSolveOptions& options, const TabularSolveResult& result,
                    const GridSituation& shown, std::ostream& out);

// One JSON object and a newline: the SPEC 7 keys that apply, plus the algorithm's own
// (`converged`, `checks`, `value_error_max`, ...) and, with record_sweeps, `sweeps_shown`.
void WriteSolveJson(const TabularSolveOptions& options, const TabularSolveResult& result,
                    std::ostream& out);

// V (or max_a Q) and one action symbol per cell of the 5x5 grid, walls as on the map.
// `values` and `actions` have 25 cells, row * 5 + col.
void DrawValueGrid(std::span<const double> values, std::span<const int> actions, std::ostream& out);

}  // namespace taxirl
