// taxi plot: learning curves of one or more runs (learner/presentation/learning_curves.h).
#include <iostream>
#include <string>
#include <vector>

#include "common/cli/cli.h"
#include "common/files/file_system.h"
#include "deploy/cli/commands.h"
#include "learner/presentation/learning_curves.h"

namespace taxirl::commands {

int Plot(int argc, const char* const* argv) {
  CLI::App app(
      "Draw the learning curves of runs (their folders or metrics.jsonl files), overlaid; "
      "three runs or more also as median and range.",
      argv[0]);
  bool quiet = false;
  std::vector<std::string> runs;
  std::string out;
  std::string title = "taxirl learning curves";
  cli::AddStandardOptions(&app, &quiet);
  app.add_option("runs", runs, "Run folders (or their metrics.jsonl)")->required();
  app.add_option("--out", out, "Output file: F.html (self-contained), F.svg or F.png")->required();
  app.add_option("--title", title, "Title of the page")->capture_default_str();
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  // An existing page is redrawn; a link, a FIFO or a device in its place is refused untouched.
  if (Status status = CheckReplaceableFile(PosixFileSystem(), out); !status.ok()) {
    std::cerr << argv[0] << ": error: --out " << status.message() << "\n";
    return cli::ExitStatusOf(status);
  }
  std::vector<RunCurve> curves;
  for (const std::string& run : runs) {
    auto curve = ReadRunCurve(run);
    if (!curve.ok()) {
      std::cerr << argv[0] << ": error: " << curve.status().message() << "\n";
      return cli::kExitFailure;
    }
    curves.push_back(std::move(*curve));
  }
  if (Status written = WriteCurves(curves, out, title); !written.ok()) {
    std::cerr << argv[0] << ": error: " << written.message() << "\n";
    return cli::kExitFailure;
  }
  if (!quiet) std::cerr << argv[0] << ": wrote " << out << " (" << curves.size() << " runs)\n";
  return cli::kExitOk;
}

}  // namespace taxirl::commands
