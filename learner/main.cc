// taxi-learner: the parameter server of distributed A3C (SPEC 6). Parses the options, binds
// the endpoint, runs LearnerService until training is over, prints the report.

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "common/cli/cli.h"
#include "common/cli/train_flags.h"
#include "common/files/checkpoint.h"
#include "common/process/process_limits.h"
#include "common/process/processor_affinity.h"
#include "common/process/stop_signal.h"
#include "common/wire/curve_setup.h"
#include "common/wire/frame_limits.h"
#include "common/wire/transport.h"
#include "learner/presentation/dashboard.h"
#include "learner/presentation/policy_grid.h"
#include "learner/service/learner_service.h"
#include "learner/training/run_folder.h"
#include "learner/training/training_report.h"

namespace taxirl {
namespace {

// The options of this program beside the training and learner options.
struct ProgramFlags {
  bool quiet = false;
  bool json = false;
  std::string log_level = "info";
  std::string http;
  bool http_public = false;
  bool insecure = false;
  bool force = false;
  int cpu = -1;        // the processor to run on, -1: any
  int io_threads = 0;  // ZeroMQ I/O threads; 0: by the processors this process may use
  TrainOptions train;
  LearnerOptions learner;
};

constexpr int kMaxIoThreads = 16;

// The exit status `code` after "taxi-learner: error: `message`" on stderr.
int Fail(std::string_view message, int code) {
  std::cerr << "taxi-learner: error: " << message << "\n";
  return code;
}

void AddProgramFlags(CLI::App* app, ProgramFlags* flags) {
  cli::AddStandardOptions(app, &flags->quiet);
  AddTrainOptions(app, &flags->train);
  AddLearnerOptions(app, &flags->learner);
  std::optional<cli::HelpGroup> group;
  group.emplace(app, cli::kRunGroup);
  app->add_option("--cpu", flags->cpu,
                  "Run on this processor only (0-based among the allowed; -1: any)")
      ->capture_default_str();
  group.emplace(app, cli::kOutputGroup);
  app->add_flag("--force", flags->force,
                "Overwrite an existing --checkpoint file (without --resume)");
  app->add_flag("--json", flags->json, "End with one JSON object on stdout instead of the report");
  app->add_option("--log-level", flags->log_level, "Log level on stderr")
      ->transform(cli::ChoiceOf({"debug", "info", "warn", "error"}))
      ->capture_default_str();
  group.emplace(app, cli::kServiceGroup);
  app->add_flag("--insecure", flags->insecure,
                "Allow a plain (unauthenticated, unencrypted) bind to a non-loopback address");
  app->add_option("--http", flags->http,
                  "Serve the live dashboard, /metrics and /healthz at ADDRESS:PORT (loopback, "
                  "e.g. 127.0.0.1:8080; port 0 picks a free one and logs it)");
  app->add_flag("--http-public", flags->http_public,
                "Allow --http on a non-loopback address (needs --curve-key)");
  app->add_option("--io-threads", flags->io_threads,
                  "ZeroMQ I/O threads, which share the workers' connections (0: 2 where this "
                  "process may use 3 processors or more, else 1)")
      ->check(CLI::Range(0, kMaxIoThreads))
      ->capture_default_str();
}

// Two I/O threads need processors of their own beside the serving thread to pay: with
// fewer, the extra thread only adds wake-ups (bench/RESULTS.md, "Two I/O threads").
int IoThreads(int requested) {
  if (requested > 0) return requested;
  return AllowedProcessorCount() >= 3 ? 2 : 1;
}

// The checks of the parsed options that CLI11 cannot make; an exit status when one fails.
std::optional<int> CheckFlags(const ProgramFlags& flags, DashboardOptions* dashboard_options) {
  if (!flags.http.empty()) {
    auto parsed = ParseHttpAddress(flags.http);
    Status status = parsed.status();
    if (parsed.ok()) {
      *dashboard_options = *parsed;
      if (flags.http_public) dashboard_options->exposure = DashboardOptions::Exposure::kAnyAddress;
      status = CheckDashboardExposure(*dashboard_options, !flags.learner.curve_key.empty());
    }
    if (!status.ok()) return Fail("--" + status.message(), cli::kExitUsage);
  }
  for (Status status : {flags.train.Validate(), flags.learner.Validate()}) {
    if (!status.ok()) return Fail(status.message(), cli::kExitUsage);
  }

  return std::nullopt;
}

// Makes the run folder when none was given; the effective options for the metrics header,
// and in *written whether they go to the run's config file: not when they were read from
// it (taxi train wrote it and launched this learner with --config <run>/config).
Result<std::string> RunFolderConfig(const CLI::App& app, LearnerOptions* learner,
                                    const TrainOptions& train, ConfigFile* written) {
  if (learner->run_dir.empty()) {
    auto made =
        MakeRunDir(DefaultRunDir(train, std::chrono::system_clock::now()), RunDirUse::kFresh);
    if (!made.ok()) return made.status();
    learner->run_dir = *made;
  }
  const std::string config_file = app.get_config_ptr()->as<std::string>();
  std::error_code ignored;
  *written = !config_file.empty() && std::filesystem::equivalent(
                                         config_file, RunPaths{learner->run_dir}.config(), ignored)
                 ? ConfigFile::kKeep
                 : ConfigFile::kWrite;
  return RunConfigText(cli::EffectiveOptions(app));
}

// Connections cost descriptors; a checkpoint write must never be the one that fails: the
// limit is raised where it can be, and connections are capped below it.
std::optional<int> LimitConnections(ZmqServerOptions* transport_options) {
  Result<uint64_t> open_files = RaiseOpenFileLimit(kWantedOpenFiles);
  if (!open_files.ok()) {
    spdlog::warn(fmt::runtime("cannot raise the open-file limit: {}"),
                 open_files.status().message());
    return std::nullopt;
  }
  if (*open_files <= 2 * kReservedFileDescriptors) {
    return Fail("open-file limit " + std::to_string(*open_files) + "; required more than " +
                    std::to_string(2 * kReservedFileDescriptors) + " (ulimit -n)",
                cli::kExitFailure);
  }
  transport_options->max_connections =
      static_cast<int>(std::min<uint64_t>(*open_files - kReservedFileDescriptors, INT32_MAX));
  if (*open_files < 4096) {
    spdlog::warn(fmt::runtime("open-file limit {}: at most {} connections (raise the hard "
                              "limit, ulimit -Hn, for more)"),
                 *open_files, transport_options->max_connections);
  }
  return std::nullopt;
}

// The CURVE keys and the plain-bind rule; an exit status when they refuse this bind.
std::optional<int> SecureTransport(const ProgramFlags& flags, ZmqServerOptions* transport_options) {
  const LearnerOptions& learner = flags.learner;
  Result<ServerSecurity> security = LoadServerSecurity(learner.curve_key, learner.curve_allowed);
  if (!security.ok()) return Fail(security.status().message(), cli::kExitUsage);
  transport_options->security = *security;
  if (Status status = CheckPlainBind(learner.bind, *security,
                                     flags.insecure ? PlainBind::kAllowed : PlainBind::kLocalOnly);
      !status.ok()) {
    return Fail(status.message(), cli::kExitUsage);
  }
  if (flags.insecure && !security->server_keys) {
    spdlog::warn(fmt::runtime("--insecure: {} takes unauthenticated, unencrypted traffic; anyone "
                              "who reaches it can change the model or stop the run"),
                 learner.bind);
  }
  return std::nullopt;
}

// Refuses to overwrite a checkpoint (unless resumed or forced) or to put one in the place of
// a link, a FIFO or a device, and removes the temporary files a killed writer left.
std::optional<int> PrepareCheckpoint(const ProgramFlags& flags) {
  const std::string& checkpoint = flags.train.checkpoint;
  if (checkpoint.empty()) return std::nullopt;
  const ExistingCheckpoint existing = flags.learner.resume || flags.force
                                          ? ExistingCheckpoint::kReuse
                                          : ExistingCheckpoint::kRefuse;
  int removed = 0;
  if (Status status = PrepareCheckpointPath(checkpoint, existing, &removed); !status.ok()) {
    return Fail(status.message(), cli::ExitStatusOf(status));
  }
  if (removed > 0) {
    spdlog::info(fmt::runtime("removed {} partial temporary file(s) of {} left by a killed writer"),
                 removed, checkpoint);
  }
  return std::nullopt;
}

// Binds, trains until the run is over (serving the dashboard when asked) and prints the
// report; the exit status.
int Serve(const ProgramFlags& flags, const ZmqServerOptions& transport_options,
          const DashboardOptions& dashboard_options, const std::string& effective_options,
          const std::string& config_text, ConfigFile config_file,
          std::atomic<bool>* stop_requested) {
  auto transport = BindZmqServer(flags.learner.bind, transport_options);
  if (!transport.ok()) return Fail(transport.status().message(), cli::kExitFailure);
  auto service = LearnerService::Create(flags.train, flags.learner, std::move(*transport),
                                        config_text, config_file);
  if (!service.ok()) return Fail(service.status().message(), cli::kExitFailure);
  std::unique_ptr<Dashboard> dashboard;
  if (!flags.http.empty()) {
    auto started = Dashboard::Start(dashboard_options, **service, effective_options);
    if (!started.ok()) return Fail(started.status().message(), cli::kExitFailure);
    dashboard = std::move(*started);
    // On stderr whatever the log level: the tests and the launcher's user read the port here.
    std::fprintf(stderr, "taxi-learner: dashboard at %s\n", dashboard->url().c_str());
  }
  auto stats = (*service)->Run(stop_requested);
  dashboard.reset();
  if (!stats.ok()) return Fail(stats.status().message(), cli::kExitFailure);
  WriteReport(flags.train, (*service)->trainer().trainer_options().description, *stats,
              flags.json ? ReportFormat::kJson : ReportFormat::kText, std::cout);
  if (!flags.json) {
    Eigen::VectorXf weights;
    (*service)->server().CopyWeights(&weights);
    std::cout << PolicyGrid(flags.train, weights);
  }
  std::cout.flush();
  if (stats->stop_reason == kCannotLearn) {
    return Fail("the run cannot learn: " + stats->stop_detail, cli::kExitFailure);
  }
  return std::cout && stats->checkpoint_error.empty() ? cli::kExitOk : cli::kExitFailure;
}

}  // namespace
}  // namespace taxirl

int main(int argc, char** argv) {
  using namespace taxirl;
  std::atomic<bool>* const stop_requested = InstallStopSignalHandlers();
  CLI::App app("taxi-learner: the parameter server of distributed A3C; workers connect to it.",
               "taxi-learner");
  ProgramFlags flags;
  AddProgramFlags(&app, &flags);
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  DashboardOptions dashboard_options;
  if (auto exit_code = CheckFlags(flags, &dashboard_options)) return *exit_code;
  // Every gradient is one message: a network whose push cannot be one is refused.
  const Result<int64_t> frame_limit = FrameLimitBytes(flags.train.network_shape());
  if (!frame_limit.ok()) return Fail(frame_limit.status().message(), cli::kExitUsage);
  // Before ZeroMQ or the dashboard start a thread, so that every thread follows.
  if (flags.cpu >= 0) {
    if (Status status = PinToProcessor(flags.cpu); !status.ok()) {
      return Fail(status.message(), cli::kExitUsage);
    }
  }
  cli::PrintEffectiveOptions(app, flags.quiet);
  ConfigFile config_file = ConfigFile::kWrite;
  const Result<std::string> config_text =
      RunFolderConfig(app, &flags.learner, flags.train, &config_file);
  if (!config_text.ok()) return Fail(config_text.status().message(), cli::kExitFailure);
  // Logs go to stderr: stdout carries only the report (one JSON object with --json).
  spdlog::set_default_logger(spdlog::stderr_color_mt("taxirl"));
  spdlog::set_level(spdlog::level::from_str(flags.log_level));

  ZmqServerOptions transport_options;
  transport_options.io_threads = IoThreads(flags.io_threads);
  if (auto exit_code = LimitConnections(&transport_options)) return *exit_code;
  // Frames a few times the run's largest push are refused before they are read, so that
  // a peer cannot make the learner hold a huge message.
  transport_options.max_message_bytes = *frame_limit;
  if (auto exit_code = SecureTransport(flags, &transport_options)) return *exit_code;
  if (auto exit_code = PrepareCheckpoint(flags)) return *exit_code;
  return Serve(flags, transport_options, dashboard_options, cli::EffectiveOptions(app),
               *config_text, config_file, stop_requested);
}
