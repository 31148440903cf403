// taxi sweep: one in-process training run per seed (deploy/cli/in_process.h), each in its
// own run folder, then the results table (markdown and CSV, learner/presentation/sweep_table.h) and
// the overlaid curves.
#include <charconv>
#include <chrono>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "common/cli/cli.h"
#include "common/cli/train_flags.h"
#include "common/files/checkpoint.h"
#include "common/process/stop_signal.h"
#include "common/training/train_options.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/in_process.h"
#include "learner/presentation/learning_curves.h"
#include "learner/presentation/sweep_table.h"
#include "learner/training/run_folder.h"
#include "learner/training/trainer.h"

namespace taxirl::commands {
namespace {

// "1-10" or "4": the seeds, first to last.
Result<std::vector<uint64_t>> ParseSeeds(const std::string& text) {
  const size_t dash = text.find('-');
  uint64_t first = 0, last = 0;
  const std::string a = text.substr(0, dash),
                    b = dash == std::string::npos ? a : text.substr(dash + 1);
  const auto [end_a, error_a] = std::from_chars(a.data(), a.data() + a.size(), first);
  const auto [end_b, error_b] = std::from_chars(b.data(), b.data() + b.size(), last);
  if (a.empty() || b.empty() || error_a != std::errc() || error_b != std::errc() ||
      end_a != a.data() + a.size() || end_b != b.data() + b.size() || last < first ||
      last - first >= 1000) {
    return Status::InvalidArgument(
        "--seeds: required A-B (A <= B, at most 1000 seeds) or A, got '" + text + "'");
  }
  std::vector<uint64_t> seeds;
  for (uint64_t seed = first; seed <= last; ++seed) seeds.push_back(seed);
  return seeds;
}

Result<SweepRun> TrainSeed(TrainOptions options, int workers, uint64_t seed, const std::string& dir,
                           const std::atomic<bool>* interrupted) {
  options.seed = seed;
  TrainerOptions trainer_options;
  trainer_options.run_dir = dir + "/seed" + std::to_string(seed);
  trainer_options.progress_seconds = 0;
  trainer_options.description = {
      .program = "taxi sweep", .mode = "in process", .launched_workers = workers};
  auto trainer = Trainer::Create(options, trainer_options);
  if (!trainer.ok()) return trainer.status();
  auto stats = in_process::Train(trainer->get(), workers, interrupted);
  if (!stats.ok()) return stats.status();
  return SweepRun{seed, trainer_options.run_dir, *stats};
}

}  // namespace

int Sweep(int argc, const char* const* argv) {
  CLI::App app("Train one in-process run per seed; write a results table and the curves.", argv[0]);
  bool quiet = false;
  std::string seeds_text = "1-10", out;
  int workers = 2;
  TrainOptions options;
  cli::AddStandardOptions(&app, &quiet);
  AddTrainOptions(&app, &options);
  app.add_option("--seeds", seeds_text, "Seeds to run: A-B or A")->capture_default_str();
  app.add_option("--workers", workers, "Actors of each run, taking turns in this process, 1 to 256")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app.add_option("--out", out,
                 "Folder of the sweep (default: runs/sweep-<algorithm>-<game>-<UTC time>)");
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  if (std::optional<std::string> refused = in_process::RefusedOption(app)) {
    std::cerr << argv[0] << ": error: " << *refused << "\n";
    return cli::kExitUsage;
  }
  auto seeds = ParseSeeds(seeds_text);
  for (const Status& status : {seeds.status(), options.Validate()}) {
    if (!status.ok()) {
      std::cerr << argv[0] << ": error: " << status.message() << "\n";
      return cli::kExitUsage;
    }
  }
  // Every seed writes --checkpoint in turn: it must not overwrite an earlier run's, nor take
  // the place of a link, a FIFO or a device. Checked before any folder is made.
  if (!options.checkpoint.empty()) {
    if (Status status = PrepareCheckpointPath(options.checkpoint, ExistingCheckpoint::kRefuse);
        !status.ok()) {
      std::cerr << argv[0] << ": error: " << status.message() << "\n";
      return cli::ExitStatusOf(status);
    }
  }
  cli::PrintEffectiveOptions(app, quiet);
  const std::string name = "sweep-" + std::string(AlgorithmName(options.algorithm)) + "-" +
                           std::string(GameName(options.game.game));
  auto dir =
      out.empty()
          ? MakeRunDir("runs/" + name + "-" + UtcFolderTime(std::chrono::system_clock::now()),
                       RunDirUse::kFresh)
          : MakeRunDir(out, RunDirUse::kExisting);
  if (!dir.ok()) {
    std::cerr << argv[0] << ": error: " << dir.status().message() << "\n";
    return cli::kExitFailure;
  }
  const std::atomic<bool>* interrupted = InstallStopSignalHandlers();
  std::vector<SweepRun> runs;
  std::vector<RunCurve> curves;
  for (const uint64_t seed : *seeds) {
    auto run = TrainSeed(options, workers, seed, *dir, interrupted);
    if (!run.ok()) {
      std::cerr << argv[0] << ": error: seed " << seed << ": " << run.status().message() << "\n";
      return cli::kExitFailure;
    }
    std::cerr << argv[0] << ": seed " << seed << ": " << run->stats.stop_reason << " after "
              << run->stats.env_steps << " env steps, gap " << run->stats.score.gap << "\n";
    runs.push_back(std::move(*run));
    if (auto curve = ReadRunCurve(runs.back().run_dir); curve.ok()) curves.push_back(*curve);
    if (interrupted->load()) break;
  }
  const std::string markdown = SweepMarkdown(runs, name + " over seeds " + seeds_text);
  for (const Status& status :
       {WriteTextFile(*dir + "/results.md", markdown),
        WriteTextFile(*dir + "/results.csv", SweepCsv(runs)),
        curves.empty() ? Status::Ok() : WriteCurves(curves, *dir + "/curves.html", name)}) {
    if (!status.ok()) {
      std::cerr << argv[0] << ": error: " << status.message() << "\n";
      return cli::kExitFailure;
    }
  }
  std::cout << markdown << "\nwritten to " << *dir << " (results.md, results.csv, curves.html)\n";
  return cli::kExitOk;
}

}  // namespace taxirl::commands
