// taxi-worker: one A3C worker (SPEC 6). Parses the options, connects to the learner and runs
// WorkerService until the learner says training is over; exits 0 then.

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "common/base/json_text.h"
#include "common/cli/cli.h"
#include "common/process/process_priority.h"
#include "common/process/processor_affinity.h"
#include "common/process/stop_signal.h"
#include "common/wire/curve_setup.h"
#include "common/wire/transport.h"
#include "worker/worker_service.h"

namespace taxirl {
namespace {

// The options of this program beside the worker's.
struct ProgramFlags {
  bool quiet = false;
  bool json = false;
  std::string log_level = "info";
  int cpu = -1;  // the processor to run on, -1: any
  int nice = 0;  // steps below the priority it was started with
  WorkerOptions worker;
};

void AddProgramFlags(CLI::App* app, ProgramFlags* flags) {
  cli::AddStandardOptions(app, &flags->quiet);
  AddWorkerOptions(app, &flags->worker);
  {
    const cli::HelpGroup run(app, cli::kRunGroup);
    app->add_option("--cpu", flags->cpu,
                    "Run on this processor only (0-based among the allowed; -1: any)")
        ->capture_default_str();
    app->add_option("--nice", flags->nice,
                    "Run this many steps lower in priority (0-19), so that a learner on the "
                    "same processor is not kept waiting")
        ->check(CLI::Range(0, 19))
        ->capture_default_str();
  }
  const cli::HelpGroup output(app, cli::kOutputGroup);
  app->add_flag("--json", flags->json,
                "End with one JSON object of this worker's counters on stdout");
  app->add_option("--log-level", flags->log_level, "Log level on stderr")
      ->transform(cli::ChoiceOf({"debug", "info", "warn", "error"}))
      ->capture_default_str();
}

// The exit status `code` after "taxi-worker: error: `message`" on stderr.
int Fail(std::string_view message, int code) {
  std::cerr << "taxi-worker: error: " << message << "\n";
  return code;
}

// The --json report: one object of the worker's counters on stdout.
void WriteJsonReport(const std::string& id, const WorkerStats& s, double waiting_share) {
  nlohmann::ordered_json report;
  report["worker"] = id;
  report["stop_reason"] = s.stop_reason;
  report["pushes"] = s.pushes;
  report["applied"] = s.applied;
  report["rejected_stale"] = s.rejected_stale;
  report["rejected_other"] = s.rejected_other;
  report["env_steps"] = s.env_steps;
  report["episodes"] = s.episodes;
  report["registrations"] = s.registrations;
  report["reconnects"] = s.reconnects;
  report["bytes_pushed"] = s.bytes_pushed;
  report["seconds"] = s.seconds;
  report["seconds_waiting"] = s.seconds_waiting;
  report["waiting_share"] = waiting_share;
  std::cout << JsonText(report) << std::endl;
}

}  // namespace
}  // namespace taxirl

int main(int argc, char** argv) {
  using namespace taxirl;
  std::atomic<bool>* const stop_requested = InstallStopSignalHandlers();
  CLI::App app("taxi-worker: rolls out, computes gradients and pushes them to taxi-learner.",
               "taxi-worker");
  ProgramFlags flags;
  AddProgramFlags(&app, &flags);
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  const WorkerOptions& options = flags.worker;
  if (Status status = options.Validate(); !status.ok()) {
    return Fail(status.message(), cli::kExitUsage);
  }
  // Before ZeroMQ starts its I/O thread, so that it follows.
  if (flags.cpu >= 0) {
    if (Status status = PinToProcessor(flags.cpu); !status.ok()) {
      return Fail(status.message(), cli::kExitUsage);
    }
  }
  if (Status status = LowerPriority(flags.nice); !status.ok()) {
    return Fail(status.message(), cli::kExitFailure);
  }
  cli::PrintEffectiveOptions(app, flags.quiet);
  // Logs go to stderr: stdout carries only the report (one JSON object with --json).
  spdlog::set_default_logger(spdlog::stderr_color_mt("taxirl"));
  spdlog::set_level(spdlog::level::from_str(flags.log_level));

  Result<ClientSecurity> security = LoadClientSecurity(options.curve_key, options.curve_server_key);
  if (!security.ok()) return Fail(security.status().message(), cli::kExitUsage);
  auto transport = ConnectZmqClient(options.connect, *security);
  if (!transport.ok()) return Fail(transport.status().message(), cli::kExitFailure);
  auto service = WorkerService::Create(options, std::move(*transport));
  if (!service.ok()) return Fail(service.status().message(), cli::kExitUsage);
  auto stats = (*service)->Run(stop_requested);
  if (!stats.ok()) return Fail(stats.status().message(), cli::kExitFailure);
  const WorkerStats& s = *stats;
  const double waiting_share = s.seconds > 0 ? s.seconds_waiting / s.seconds : 0.0;
  if (flags.json) WriteJsonReport((*service)->id(), s, waiting_share);
  spdlog::info(fmt::runtime("worker {}: {} ({} pushes, {} applied, {} stale; waited on the "
                            "learner {:.0f}% of {:.2f} s)"),
               (*service)->id(), s.stop_reason, s.pushes, s.applied, s.rejected_stale,
               100.0 * waiting_share, s.seconds);
  std::fflush(stdout);
  return s.stop_reason == "gave up" ? cli::kExitFailure : cli::kExitOk;
}
