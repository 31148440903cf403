// taxi train: trains the actor-critic (a3c, a2c) or VPG policy of SPEC 5.
//
// --in-process runs the learning rule and the parameter server in this process, one after
// the other, without sockets: for teaching and for testing the math alone. Without it,
// training is distributed over a learner and worker processes (issue 5). Either way the
// run writes its folder (learner/run_folder.h) and the same report (learner/trainer.h).

#include <chrono>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "common/cli.h"
#include "common/frame_limits.h"
#include "common/stop_signal.h"
#include "common/train_flags.h"
#include "common/train_options.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/launcher.h"
#include "learner/run_folder.h"
#include "learner/trainer.h"
#include "learner/training_report.h"
#include "worker/learning_rules.h"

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

int TrainInProcess(const TrainOptions& options, const TrainerOptions& trainer_options, bool json) {
  std::atomic<bool>* const interrupted = InstallStopSignalHandlers();
  auto trainer = Trainer::Create(options, trainer_options);
  if (!trainer.ok()) {
    std::cerr << "taxi train: error: " << trainer.status().message() << "\n";
    return cli::kExitFailure;
  }
  const auto rule = MakeLearningRule(options);
  auto stats = (*trainer)->RunInProcess(rule.get(), interrupted);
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

}  // namespace

int Train(int argc, const char* const* argv) {
  CLI::App app("Train a policy-gradient agent (a3c, a2c or vpg) and score it exactly.", argv[0]);
  bool quiet = false, json = false, in_process = false;
  int workers = 2;
  std::string run_dir, resume;
  TrainOptions options;
  cli::AddStandardOptions(&app, &quiet);
  AddTrainOptions(&app, &options);
  std::optional<cli::HelpGroup> group;
  group.emplace(&app, cli::kServiceGroup);
  app.add_flag("--in-process", in_process,
               "Run the learning rule and the optimiser in this process, without sockets");
  app.add_option("--workers", workers, "Worker processes (distributed training), 1 to 256")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  launcher::LaunchOptions launch;
  app.add_option("--http", launch.http,
                 "Distributed: the learner serves its live dashboard at ADDRESS:PORT "
                 "(loopback, e.g. 127.0.0.1:8080; port 0 picks a free one)");
  app.add_flag("--http-public", launch.http_public,
               "Allow --http on a non-loopback address (needs the learner's CURVE)");
  cli::AddChoiceOption(&app, "--pin", {{"on", true}, {"off", false}}, &launch.pin,
                       "Distributed: each process on a processor of its own where there are "
                       "enough (the learner on the last, the workers round the rest)");
  group.emplace(&app, cli::kOutputGroup);
  app.add_flag("--json", json, "End with one JSON object on stdout instead of the report");
  app.add_option("--run-dir", run_dir,
                 "Folder of the run: config, checkpoint, metrics.jsonl, report.json "
                 "(default: runs/<algorithm>-<game>-seed<S>-<UTC time>)");
  app.add_option("--resume", resume, "Continue the run in this folder (with its config)")
      ->excludes("--run-dir");
  group.reset();
  const std::vector<std::string> args = WithResumedConfig(argc, argv);
  std::vector<const char*> arg_pointers;
  for (const std::string& arg : args) arg_pointers.push_back(arg.c_str());
  if (auto exit_code = cli::Parse(&app, static_cast<int>(args.size()), arg_pointers.data())) {
    return *exit_code;
  }
  if (in_process && !launch.http.empty()) {
    std::cerr << argv[0] << ": error: --http: the dashboard is served by the learner; required "
              << "distributed training, got --in-process\n";
    return cli::kExitUsage;
  }
  if (Status status = options.Validate(); !status.ok()) {
    std::cerr << argv[0] << ": error: " << status.message() << "\n";
    return cli::kExitUsage;
  }
  // Distributed, every gradient travels as one message: refuse a network whose push cannot.
  if (!in_process) {
    if (Result<int64_t> limit = FrameLimitBytes(options.network_shape()); !limit.ok()) {
      std::cerr << argv[0] << ": error: " << limit.status().message() << "\n";
      return cli::kExitUsage;
    }
  }
  cli::PrintEffectiveOptions(app, quiet);
  if (!resume.empty()) {
    run_dir = resume;
  } else {
    // A folder given is made if it does not exist (and must not hold a run: the trainer
    // checks); the default one gets a new name.
    auto made = run_dir.empty()
                    ? MakeRunDir(DefaultRunDir(options, std::chrono::system_clock::now()),
                                 RunDirUse::kFresh)
                    : MakeRunDir(run_dir, RunDirUse::kExisting);
    if (!made.ok()) {
      std::cerr << "taxi train: error: " << made.status().message() << "\n";
      return cli::kExitFailure;
    }
    run_dir = *made;
  }
  const ResumeMode resume_mode = resume.empty() ? ResumeMode::kFresh : ResumeMode::kContinue;
  if (!quiet) std::cerr << "taxi train: run folder " << run_dir << "\n";
  if (!in_process) {
    launch.workers = workers;
    launch.json = json;
    launch.run_dir = run_dir;
    launch.resume = resume_mode;
    return launcher::RunDistributed(options, launch);
  }
  TrainerOptions trainer_options;
  trainer_options.run_dir = run_dir;
  trainer_options.resume = resume_mode;
  trainer_options.config_text = RunConfigText(cli::EffectiveOptions(app));
  trainer_options.description = {
      .program = "taxi train", .mode = "in process", .launched_workers = 1};
  return TrainInProcess(options, trainer_options, json);
}

}  // namespace taxirl::commands
