// Learning curves of finished or running runs (`taxi plot`, `taxi sweep`): the metrics.jsonl
// of each run folder (learner/training/run_folder.h) drawn as one self-contained HTML page with
// Chart.js (Debian's libjs-chart.js, built into the program as the dashboard's is, and inlined:
// the page needs no network and no file at run time), or as SVG/PNG.
// Charts: the exact greedy gap on a log scale against env steps and against seconds, the
// greedy and stochastic scores, steps/s, the losses and the entropy; runs overlaid, and
// with three runs or more the median and range of the gap over them (a seed sweep).
// Reentrant functions; nothing is kept between calls.
#pragma once

#include <string>
#include <vector>

#include "common/base/status.h"

namespace taxirl {

// One run's curve: its name and the check lines of its metrics file.
struct RunCurve {
  std::string name;  // the run folder's last component
  std::vector<double> env_steps, seconds, gap, score, stochastic_score, steps_per_second,
      policy_loss, value_loss, entropy;  // NaN where a line had null
};

// Reads <run>/metrics.jsonl (or `run` itself when it is a file). Fails on a missing file,
// a line that is not JSON, or a file without any exact check.
Result<RunCurve> ReadRunCurve(const std::string& run);

// The HTML page of `runs`; `chart_js` is the library's source text.
std::string CurvesHtml(const std::vector<RunCurve>& runs, const std::string& chart_js,
                       const std::string& title);

// Writes the curves of `runs` to `out`: .html (CurvesHtml with the built-in Chart.js), .png
// (that page rendered by headless chromium) or .svg (gnuplot). `out` must name nothing or a
// regular file (CheckReplaceableFile: InvalidArgument for a link, a FIFO, a device). The
// tool that is missing is named in the error.
Status WriteCurves(const std::vector<RunCurve>& runs, const std::string& out,
                   const std::string& title);

}  // namespace taxirl
