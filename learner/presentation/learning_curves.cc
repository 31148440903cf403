#include "learner/presentation/learning_curves.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/base/json_text.h"
#include "common/process/child_process.h"
#include "learner/dashboard_assets.h"
#include "learner/training/run_folder.h"

namespace taxirl {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// A log scale cannot show 0: a gap of 0 (or a rounding error below it) is drawn here.
constexpr double kGapFloor = 1e-4;
// Points of the common env-steps grid on which a sweep's median and range are drawn.
constexpr int kBandPoints = 80;

double Number(const nlohmann::json& line, const char* key) {
  const auto it = line.find(key);
  return it != line.end() && it->is_number() ? it->get<double>() : kNaN;
}

nlohmann::json Points(const std::vector<double>& x, const std::vector<double>& y, bool gap) {
  nlohmann::json points = nlohmann::json::array();
  for (size_t k = 0; k < x.size(); ++k) {
    if (!std::isfinite(y[k])) continue;
    points.push_back({{"x", x[k]}, {"y", gap ? std::max(y[k], kGapFloor) : y[k]}});
  }
  return points;
}

// The value of a step function (the last check at or before `steps`).
double At(const RunCurve& run, double steps) {
  double value = kNaN;
  for (size_t k = 0; k < run.env_steps.size() && run.env_steps[k] <= steps; ++k) value = run.gap[k];
  return value;
}

// Median, min and max of the runs' gaps on a common grid of env steps (up to where the
// shortest run ends, so that every run counts at every point).
nlohmann::json GapBand(const std::vector<RunCurve>& runs) {
  double end = std::numeric_limits<double>::infinity();
  double start = 0.0;
  for (const RunCurve& run : runs) {
    end = std::min(end, run.env_steps.back());
    start = std::max(start, run.env_steps.front());
  }
  nlohmann::json band = {{"median", nlohmann::json::array()},
                         {"min", nlohmann::json::array()},
                         {"max", nlohmann::json::array()}};
  for (int k = 0; k < kBandPoints && end > start; ++k) {
    const double steps = start + (end - start) * k / (kBandPoints - 1);
    std::vector<double> values;
    for (const RunCurve& run : runs) values.push_back(std::max(At(run, steps), kGapFloor));
    std::sort(values.begin(), values.end());
    const size_t n = values.size();
    const double median = n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
    band["median"].push_back({{"x", steps}, {"y", median}});
    band["min"].push_back({{"x", steps}, {"y", values.front()}});
    band["max"].push_back({{"x", steps}, {"y", values.back()}});
  }
  return band;
}

// The page's script: draws CHARTS (x, y, log) from RUNS and BAND.
constexpr char kScript[] = R"JS(
const colors = ['#1f77b4','#d62728','#2ca02c','#ff7f0e','#9467bd','#8c564b','#e377c2',
                '#7f7f7f','#bcbd22','#17becf'];
function draw(id, title, xLabel, yLabel, datasets, logY) {
  const canvas = document.createElement('canvas');
  canvas.id = id;
  const box = document.createElement('div');
  box.className = 'chart';
  box.appendChild(canvas);
  document.getElementById('charts').appendChild(box);
  new Chart(canvas, {type: 'line', data: {datasets: datasets},
    options: {animation: false, parsing: true, normalized: true,
      plugins: {title: {display: true, text: title}},
      elements: {point: {radius: 0}},
      scales: {x: {type: 'linear', title: {display: true, text: xLabel}},
               y: {type: logY ? 'logarithmic' : 'linear', title: {display: true, text: yLabel}}}}});
}
function series(key, x, suffix) {
  return RUNS.map((run, i) => ({label: run.name + (suffix || ''), data: run[key][x],
    borderColor: colors[i % colors.length], borderWidth: 1.5, fill: false}));
}
draw('gap-steps', 'Exact greedy gap (log scale) against env steps', 'env steps', 'gap',
     series('gap', 'env_steps'), true);
draw('gap-seconds', 'Exact greedy gap (log scale) against seconds', 'seconds', 'gap',
     series('gap', 'seconds'), true);
if (BAND) {
  draw('gap-band', 'Gap over ' + RUNS.length + ' runs: median and range', 'env steps', 'gap', [
    {label: 'max', data: BAND.max, borderColor: '#9ecae1', fill: false, borderWidth: 1},
    {label: 'min', data: BAND.min, borderColor: '#9ecae1', backgroundColor: 'rgba(158,202,225,0.4)',
     fill: '-1', borderWidth: 1},
    {label: 'median', data: BAND.median, borderColor: '#08519c', fill: false, borderWidth: 2}], true);
}
draw('score', 'Exact score: greedy (solid) and stochastic (dashed)', 'env steps', 'score',
     series('score', 'env_steps', ' greedy').concat(series('stochastic_score', 'env_steps',
     ' stochastic').map(d => Object.assign(d, {borderDash: [5, 4]}))), false);
draw('rate', 'Env steps per second', 'env steps', 'steps/s',
     series('steps_per_second', 'env_steps'), false);
draw('losses', 'Policy loss (solid), value loss (dashed)', 'env steps', 'loss',
     series('policy_loss', 'env_steps', ' policy').concat(series('value_loss', 'env_steps',
     ' value').map(d => Object.assign(d, {borderDash: [5, 4]}))), false);
draw('entropy', 'Policy entropy', 'env steps', 'entropy', series('entropy', 'env_steps'), false);
document.body.setAttribute('data-drawn', 'yes');
)JS";

std::string HtmlEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else
      out += c;
  }
  return out;
}

// Runs the tool `argv` (no shell) and waits; true when it exited 0.
bool RunTool(const std::vector<std::string>& argv) {
  const Result<pid_t> pid =
      Spawn(argv.front(), std::vector<std::string>(argv.begin() + 1, argv.end()), ChildKind::kTool);
  if (!pid.ok()) return false;
  ChildProcess tool{argv.front(), *pid, std::nullopt};
  Wait(&tool);
  return ExitedCleanly(tool);
}

// `text` as a gnuplot string literal. Inside single quotes gnuplot knows one escape, '' for
// ', and nothing else; a line break would end the command, so control characters become
// spaces. Run names and titles come from folder names and options: none may reach the
// script as code.
std::string GnuplotString(std::string_view text) {
  std::string quoted = "'";
  for (const char c : text) {
    if (c == '\'') {
      quoted += "''";
    } else {
      quoted += std::iscntrl(static_cast<unsigned char>(c)) ? ' ' : c;
    }
  }
  return quoted + "'";
}

bool HasControlCharacters(std::string_view text) {
  return std::any_of(text.begin(), text.end(),
                     [](char c) { return std::iscntrl(static_cast<unsigned char>(c)) != 0; });
}

Status WriteSvg(const std::vector<RunCurve>& runs, const std::string& out,
                const std::string& title) {
  // A path is used as it is, so one gnuplot cannot be given exactly is refused.
  if (HasControlCharacters(out)) {
    return Status::InvalidArgument("out: required a path without control characters, got " +
                                   GnuplotString(out));
  }
  const std::string data = out + ".dat";
  std::ostringstream table;
  std::string plot;
  for (size_t r = 0; r < runs.size(); ++r) {
    table << "# " << GnuplotString(runs[r].name) << "\n";
    for (size_t k = 0; k < runs[r].env_steps.size(); ++k) {
      if (std::isfinite(runs[r].gap[k])) {
        table << runs[r].env_steps[k] << " " << std::max(runs[r].gap[k], kGapFloor) << "\n";
      }
    }
    table << "\n\n";
    plot += std::string(r ? ", " : "") + GnuplotString(data) + " index " + std::to_string(r) +
            " with lines title " + GnuplotString(runs[r].name);
  }
  const std::string script = out + ".gp";
  std::ostringstream gp;
  gp << "set terminal svg size 900,500 dynamic\nset output " << GnuplotString(out) << "\n"
     << "set title " << GnuplotString(title + ": exact greedy gap") << "\nset xlabel 'env steps'\n"
     << "set ylabel 'gap'\nset logscale y\nset key outside right\nplot " << plot << "\n";
  // The scratch files this call wrote go whether gnuplot ran or not (one that cannot be
  // removed is no error); what stood in the place of one it could not write stays.
  Status written = WriteTextFile(data, table.str());
  if (!written.ok()) return written;
  written = WriteTextFile(script, gp.str());
  const bool ok = written.ok() && RunTool({"gnuplot", script});
  if (written.ok()) (void)PosixFileSystem().RemoveFile(script);
  (void)PosixFileSystem().RemoveFile(data);
  if (!written.ok()) return written;
  if (!ok)
    return Status::IoError("gnuplot failed to write " + out + " (apt-get install gnuplot-nox)");
  return Status::Ok();
}

}  // namespace

Result<RunCurve> ReadRunCurve(const std::string& run) {
  // A path the system cannot even stat is not a folder; the read below then says so.
  std::error_code unused;
  const std::string path =
      std::filesystem::is_directory(run, unused) ? RunPaths{run}.metrics() : run;
  std::ifstream in(path);
  if (!in)
    return Status::IoError("cannot read " + path + " (required a run folder or its metrics.jsonl)");
  RunCurve curve;
  curve.name = std::filesystem::path(run).lexically_normal().filename().string();
  if (curve.name.empty()) curve.name = std::filesystem::path(run).parent_path().filename().string();
  std::string text;
  for (int number = 1; std::getline(in, text); ++number) {
    const nlohmann::json line = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (line.is_discarded() || !line.is_object()) {
      return Status::Corruption(path + ":" + std::to_string(number) + ": required a JSON object");
    }
    if (line.value("event", "") != "check") continue;
    curve.env_steps.push_back(Number(line, "env_steps"));
    curve.seconds.push_back(Number(line, "seconds"));
    curve.gap.push_back(Number(line, "gap"));
    curve.score.push_back(Number(line, "score"));
    curve.stochastic_score.push_back(Number(line, "stochastic_score"));
    curve.steps_per_second.push_back(Number(line, "steps_per_second"));
    curve.policy_loss.push_back(Number(line, "policy_loss"));
    curve.value_loss.push_back(Number(line, "value_loss"));
    curve.entropy.push_back(Number(line, "entropy"));
  }
  if (curve.env_steps.empty())
    return Status::InvalidArgument(path + ": required exact checks, got none");
  return curve;
}

std::string CurvesHtml(const std::vector<RunCurve>& runs, const std::string& chart_js,
                       const std::string& title) {
  nlohmann::json data = nlohmann::json::array();
  for (const RunCurve& run : runs) {
    nlohmann::json entry = {{"name", run.name}};
    auto both = [&](const char* key, const std::vector<double>& y, bool gap) {
      entry[key] = {{"env_steps", Points(run.env_steps, y, gap)},
                    {"seconds", Points(run.seconds, y, gap)}};
    };
    both("gap", run.gap, true);
    both("score", run.score, false);
    both("stochastic_score", run.stochastic_score, false);
    both("steps_per_second", run.steps_per_second, false);
    both("policy_loss", run.policy_loss, false);
    both("value_loss", run.value_loss, false);
    both("entropy", run.entropy, false);
    data.push_back(std::move(entry));
  }
  const nlohmann::json band = runs.size() >= 3 ? GapBand(runs) : nlohmann::json(nullptr);
  return "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" + HtmlEscape(title) +
         "</title>\n<style>body{font-family:sans-serif;margin:1em}.chart{width:900px;"
         "height:420px;margin-bottom:2em}</style>\n<script>" +
         chart_js + "</script>\n</head><body>\n<h1>" + HtmlEscape(title) +
         "</h1>\n<div id=\"charts\"></div>\n<script>\nconst RUNS = " + ScriptJsonText(data) +
         ";\nconst BAND = " + ScriptJsonText(band) + ";\n" + kScript +
         "</script>\n</body></html>\n";
}

Status WriteCurves(const std::vector<RunCurve>& runs, const std::string& out,
                   const std::string& title) {
  // gnuplot and chromium write `out` in place, through a link, into a FIFO or a device.
  if (Status status = CheckReplaceableFile(PosixFileSystem(), out); !status.ok()) return status;
  const std::string extension = std::filesystem::path(out).extension().string();
  if (extension == ".svg") return WriteSvg(runs, out, title);
  if (extension != ".html" && extension != ".png") {
    return Status::InvalidArgument("out: required F.html, F.svg or F.png, got " + out);
  }
  const std::string chart_js(reinterpret_cast<const char*>(assets::kChartJs),
                             sizeof(assets::kChartJs));
  const std::string html = CurvesHtml(runs, chart_js, title);
  if (extension == ".html") return WriteTextFile(out, html);
  const std::string page = out + ".html";
  if (Status status = WriteTextFile(page, html); !status.ok()) return status;
  // The page is `out` + ".html": one absolute path serves both.
  std::error_code error;
  const std::string absolute_out = std::filesystem::absolute(out, error).string();
  const bool ok =
      !error && RunTool({"chromium", "--headless", "--no-sandbox", "--disable-gpu",
                         "--hide-scrollbars", "--window-size=960,3200",
                         "--screenshot=" + absolute_out, "file://" + absolute_out + ".html"});
  (void)PosixFileSystem().RemoveFile(page);  // scratch: one that cannot be removed is no error
  if (error) return Status::IoError("cannot make " + out + " an absolute path: " + error.message());
  if (!ok)
    return Status::IoError("headless chromium failed to write " + out +
                           " (apt-get install chromium)");
  return Status::Ok();
}

}  // namespace taxirl
