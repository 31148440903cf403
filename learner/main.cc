// taxi-learner: the parameter server of distributed A3C (SPEC 6). Parses the options, binds
// the endpoint, runs LearnerService until training is over, prints the report.

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "common/cli.h"
#include "common/stop_signal.h"
#include "common/train_options.h"
#include "common/transport.h"
#include "learner/learner_service.h"
#include "learner/run_folder.h"
#include "learner/training_report.h"

int main(int argc, char** argv) {
  using namespace taxirl;
  std::atomic<bool>* const stop_requested = InstallStopSignalHandlers();
  CLI::App app("taxi-learner: the parameter server of distributed A3C; workers connect to it.",
               "taxi-learner");
  bool quiet = false;
  bool json = false;
  std::string log_level = "info";
  TrainOptions options;
  LearnerOptions learner;
  cli::AddStandardOptions(&app, &quiet);
  AddTrainOptions(&app, &options);
  AddLearnerOptions(&app, &learner);
  app.add_flag("--json", json, "End with one JSON object on stdout instead of the report");
  app.add_option("--log-level", log_level, "Log level on stderr")
      ->check(CLI::IsMember({"debug", "info", "warn", "error"}))
      ->capture_default_str();
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  for (Status status : {options.Validate(), learner.Validate()}) {
    if (!status.ok()) {
      std::cerr << "taxi-learner: error: " << status.message() << "\n";
      return cli::kExitUsage;
    }
  }
  cli::PrintEffectiveOptions(app, quiet);
  // The run's config file: these options, unless they were read from it (taxi train wrote
  // it and launched this learner with --config <run>/config).
  if (learner.run_dir.empty()) {
    learner.run_dir = DefaultRunDir(options, std::chrono::system_clock::now());
    auto made = MakeRunDir(learner.run_dir, RunDirUse::kFresh);
    if (!made.ok()) {
      std::cerr << "taxi-learner: error: " << made.status().message() << "\n";
      return cli::kExitFailure;
    }
    learner.run_dir = *made;
  }
  const std::string config_file = app.get_config_ptr()->as<std::string>();
  std::error_code ignored;
  const bool config_is_the_runs =
      !config_file.empty() &&
      std::filesystem::equivalent(config_file, RunPaths{learner.run_dir}.config(), ignored);
  const std::string config_text =
      config_is_the_runs ? "" : RunConfigText(cli::EffectiveOptions(app));
  // Logs go to stderr: stdout carries only the report (one JSON object with --json).
  spdlog::set_default_logger(spdlog::stderr_color_mt("taxirl"));
  spdlog::set_level(spdlog::level::from_str(log_level));

  ZmqServerOptions transport_options;
  if (!learner.curve_key.empty()) {
    auto keys = ReadCurveKeyPair(learner.curve_key);
    auto allowed = ReadCurvePublicKeys(learner.curve_allowed);
    for (const Status& status : {keys.status(), allowed.status()}) {
      if (!status.ok()) {
        std::cerr << "taxi-learner: error: " << status.message() << "\n";
        return cli::kExitUsage;
      }
    }
    transport_options.security.server_keys = *keys;
    transport_options.security.allowed_client_keys = *allowed;
  }
  auto transport = BindZmqServer(learner.bind, transport_options);
  if (!transport.ok()) {
    std::cerr << "taxi-learner: error: " << transport.status().message() << "\n";
    return cli::kExitFailure;
  }
  auto service = LearnerService::Create(options, learner, std::move(*transport), config_text);
  if (!service.ok()) {
    std::cerr << "taxi-learner: error: " << service.status().message() << "\n";
    return cli::kExitFailure;
  }
  auto stats = (*service)->Run(stop_requested);
  if (!stats.ok()) {
    std::cerr << "taxi-learner: error: " << stats.status().message() << "\n";
    return cli::kExitFailure;
  }
  WriteReport(options, (*service)->trainer().trainer_options().description, *stats,
              json ? ReportFormat::kJson : ReportFormat::kText, std::cout);
  if (!json) {
    Eigen::VectorXf weights;
    (*service)->server().CopyWeights(&weights);
    std::cout << PolicyGrid(options, weights);
  }
  std::cout.flush();
  return std::cout && stats->checkpoint_error.empty() ? cli::kExitOk : cli::kExitFailure;
}
