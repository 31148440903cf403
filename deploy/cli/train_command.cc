// taxi train: trains the actor-critic (a3c, a2c) or VPG policy of SPEC 5.
//
// Training is distributed over a learner and --workers worker processes; --in-process runs
// the same algorithm with as many actors taking turns in this process, without sockets
// (deploy/cli/in_process.h). Either way the run writes its folder (learner/training/run_folder.h)
// and the same report (learner/training/trainer.h).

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
#include "common/wire/frame_limits.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/in_process.h"
#include "deploy/cli/launcher.h"
#include "learner/training/run_folder.h"
#include "learner/training/trainer.h"
#include "learner/training/training_report.h"

namespace taxirl::commands {
namespace {

// `--resume RUN` reads RUN/config before the command line (which still wins), so a resumed
// run trains with the options it started with. An explicit --config is left alone.
std::vector<std::string> WithResumedConfig(int argc, const char* const* argv) {
  std::vector<std::string> args(argv, argv + argc);
  std::string resume;
  bool has_config = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--config" || arg.rfind("--config=", 0) == 0) has_config = true;
    if (arg == "--resume" && i + 1 < argc) resume = argv[i + 1];
    if (arg.rfind("--resume=", 0) == 0) resume = arg.substr(9);
  }
  if (!resume.empty() && !has_config) {
    args.insert(args.begin() + 1, {"--config", RunPaths{resume}.config()});
  }
  return args;
}

int TrainInProcess(const TrainOptions& options, const TrainerOptions& trainer_options, int workers,
                   bool json) {
  std::atomic<bool>* const interrupted = InstallStopSignalHandlers();
  auto trainer = Trainer::Create(options, trainer_options);
  if (!trainer.ok()) {
    std::cerr << "taxi train: error: " << trainer.status().message() << "\n";
    return cli::kExitFailure;
  }
  auto stats = in_process::Train(trainer->get(), workers, interrupted);
  if (!stats.ok()) {
    std::cerr << "taxi train: error: " << stats.status().message() << "\n";
    return cli::kExitFailure;
  }
  WriteReport(options, trainer_options.description, *stats,
              json ? ReportFormat::kJson : ReportFormat::kText, std::cout);
  std::cout.flush();
  if (stats->stop_reason == kCannotLearn) {
    std::cerr << "taxi train: error: the run cannot learn: " << stats->stop_detail << "\n";
    return cli::kExitFailure;
  }
  return std::cout && stats->checkpoint_error.empty() ? cli::kExitOk : cli::kExitFailure;
}

// The command's own options beside the training options.
struct TrainFlags {
  bool quiet = false;
  bool json = false;
  bool in_process = false;
  int workers = 2;
  std::string run_dir;
  std::string resume;
  launcher::LaunchOptions launch;  // its dashboard and pinning; the rest is filled in Train
};

void AddTrainFlags(CLI::App* app, TrainFlags* flags) {
  std::optional<cli::HelpGroup> group;
  group.emplace(app, cli::kServiceGroup);
  app->add_flag("--in-process", flags->in_process,
                "Run the same algorithm in this process, without sockets: the workers are "
                "actors taking turns");
  app->add_option("--workers", flags->workers,
                  "Workers, 1 to 256: processes, or with --in-process actors in this process")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app->add_option("--http", flags->launch.http,
                  "Distributed: the learner serves its live dashboard at ADDRESS:PORT "
                  "(loopback, e.g. 127.0.0.1:8080; port 0 picks a free one)");
  app->add_flag("--http-public", flags->launch.http_public,
                "Allow --http on a non-loopback address (needs the learner's CURVE)");
  app->add_option("--cannot-learn-seconds", flags->launch.cannot_learn_seconds,
                  "Distributed: stop as cannot-learn (exit 1) when pushes come but none was "
                  "applied for this long (0: the learner's default, 30)")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  cli::AddChoiceOption(app, "--pin", {{"on", true}, {"off", false}}, &flags->launch.pin,
                       "Distributed: each process on a processor of its own where there are "
                       "enough (the learner on the last, the workers round the rest)");
  app->add_option("--worker-nice", flags->launch.worker_nice,
                  "Distributed: the workers run this many steps below the learner's priority, "
                  "so that a push wakes a learner sharing their processor at once")
      ->check(CLI::Range(0, 19))
      ->capture_default_str();
  group.emplace(app, cli::kOutputGroup);
  app->add_flag("--json", flags->json, "End with one JSON object on stdout instead of the report");
  app->add_option("--run-dir", flags->run_dir,
                  "Folder of the run: config, checkpoint, metrics.jsonl, report.json "
                  "(default: runs/<algorithm>-<game>-seed<S>-<UTC time>)");
  app->add_option("--resume", flags->resume, "Continue the run in this folder (with its config)")
      ->excludes("--run-dir");
}

// The checks of the parsed options that CLI11 cannot make; an exit status when one fails.
std::optional<int> CheckFlags(const char* program, const CLI::App& app, const TrainFlags& flags,
                              const TrainOptions& options) {
  if (flags.in_process) {
    if (std::optional<std::string> refused = in_process::RefusedOption(app)) {
      std::cerr << program << ": error: " << *refused << "\n";
      return cli::kExitUsage;
    }
  }

  if (Status status = options.Validate(); !status.ok()) {
    std::cerr << program << ": error: " << status.message() << "\n";
    return cli::kExitUsage;
  }
  // Distributed, every gradient travels as one message: refuse a network whose push cannot.
  if (!flags.in_process) {
    if (Result<int64_t> limit = FrameLimitBytes(options.network_shape()); !limit.ok()) {
      std::cerr << program << ": error: " << limit.status().message() << "\n";
      return cli::kExitUsage;
    }
  }
  // Before anything is made or started: a fresh run must not overwrite an earlier run's
  // checkpoint, and no run may put one in the place of a link, a FIFO or a device. (The
  // default, <run>/checkpoint, is the trainer's to check with the run folder.)
  if (!options.checkpoint.empty()) {
    const ExistingCheckpoint existing =
        flags.resume.empty() ? ExistingCheckpoint::kRefuse : ExistingCheckpoint::kReuse;
    if (Status status = PrepareCheckpointPath(options.checkpoint, existing); !status.ok()) {
      std::cerr << program << ": error: " << status.message() << "\n";
      return cli::ExitStatusOf(status);
    }
  }
  return std::nullopt;
}

// The run's folder: the resumed one, or the one given (made if it does not exist; it must
// not hold a run: the trainer checks), or a new one with the default name.
Result<std::string> RunFolder(const TrainFlags& flags, const TrainOptions& options) {
  if (!flags.resume.empty()) return flags.resume;
  return flags.run_dir.empty()
             ? MakeRunDir(DefaultRunDir(options, std::chrono::system_clock::now()),
                          RunDirUse::kFresh)
             : MakeRunDir(flags.run_dir, RunDirUse::kExisting);
}

}  // namespace

int Train(int argc, const char* const* argv) {
  CLI::App app("Train a policy-gradient agent (a3c, a2c, vpg, impala or ppo) and score it exactly.",
               argv[0]);
  TrainFlags flags;
  TrainOptions options;
  cli::AddStandardOptions(&app, &flags.quiet);
  AddTrainOptions(&app, &options);
  AddTrainFlags(&app, &flags);
  const std::vector<std::string> args = WithResumedConfig(argc, argv);
  std::vector<const char*> arg_pointers;
  for (const std::string& arg : args) arg_pointers.push_back(arg.c_str());
  if (auto exit_code = cli::Parse(&app, static_cast<int>(args.size()), arg_pointers.data())) {
    return *exit_code;
  }
  if (auto exit_code = CheckFlags(argv[0], app, flags, options)) return *exit_code;
  cli::PrintEffectiveOptions(app, flags.quiet);
  const Result<std::string> run_dir = RunFolder(flags, options);
  if (!run_dir.ok()) {
    std::cerr << "taxi train: error: " << run_dir.status().message() << "\n";
    return cli::kExitFailure;
  }
  const ResumeMode resume_mode = flags.resume.empty() ? ResumeMode::kFresh : ResumeMode::kContinue;
  if (!flags.quiet) std::cerr << "taxi train: run folder " << *run_dir << "\n";
  if (!flags.in_process) {
    launcher::LaunchOptions launch = flags.launch;
    launch.workers = flags.workers;
    launch.json = flags.json;
    launch.run_dir = *run_dir;
    launch.resume = resume_mode;
    return launcher::RunDistributed(options, launch);
  }
  TrainerOptions trainer_options;
  trainer_options.run_dir = *run_dir;
  trainer_options.resume = resume_mode;
  trainer_options.config_text = in_process::RunConfig(app);
  trainer_options.description = {
      .program = "taxi train", .mode = "in process", .launched_workers = flags.workers};
  return TrainInProcess(options, trainer_options, flags.workers, flags.json);
}

}  // namespace taxirl::commands
