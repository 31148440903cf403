// taxi-worker: one A3C worker (SPEC 6). Parses the options, connects to the learner and runs
// WorkerService until the learner says training is over; exits 0 then.

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "common/cli.h"
#include "common/curve_setup.h"
#include "common/processor_affinity.h"
#include "common/stop_signal.h"
#include "common/transport.h"
#include "worker/worker_service.h"

int main(int argc, char** argv) {
  using namespace taxirl;
  std::atomic<bool>* const stop_requested = InstallStopSignalHandlers();
  CLI::App app("taxi-worker: rolls out, computes gradients and pushes them to taxi-learner.",
               "taxi-worker");
  bool quiet = false;
  bool json = false;
  std::string log_level = "info";
  WorkerOptions options;
  int cpu = -1;
  cli::AddStandardOptions(&app, &quiet);
  AddWorkerOptions(&app, &options);
  {
    const cli::HelpGroup run(&app, cli::kRunGroup);
    app.add_option("--cpu", cpu, "Run on this processor only (0-based among the allowed; -1: any)")
        ->capture_default_str();
  }
  {
    const cli::HelpGroup output(&app, cli::kOutputGroup);
    app.add_flag("--json", json, "End with one JSON object of this worker's counters on stdout");
    app.add_option("--log-level", log_level, "Log level on stderr")
        ->transform(cli::ChoiceOf({"debug", "info", "warn", "error"}))
        ->capture_default_str();
  }
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  if (Status status = options.Validate(); !status.ok()) {
    std::cerr << "taxi-worker: error: " << status.message() << "\n";
    return cli::kExitUsage;
  }
  // Before ZeroMQ starts its I/O thread, so that it follows.
  if (cpu >= 0) {
    if (Status status = PinToProcessor(cpu); !status.ok()) {
      std::cerr << "taxi-worker: error: " << status.message() << "\n";
      return cli::kExitUsage;
    }
  }
  cli::PrintEffectiveOptions(app, quiet);
  // Logs go to stderr: stdout carries only the report (one JSON object with --json).
  spdlog::set_default_logger(spdlog::stderr_color_mt("taxirl"));
  spdlog::set_level(spdlog::level::from_str(log_level));

  Result<ClientSecurity> security = LoadClientSecurity(options.curve_key, options.curve_server_key);
  if (!security.ok()) {
    std::cerr << "taxi-worker: error: " << security.status().message() << "\n";
    return cli::kExitUsage;
  }
  auto transport = ConnectZmqClient(options.connect, *security);
  if (!transport.ok()) {
    std::cerr << "taxi-worker: error: " << transport.status().message() << "\n";
    return cli::kExitFailure;
  }
  auto service = WorkerService::Create(options, std::move(*transport));
  if (!service.ok()) {
    std::cerr << "taxi-worker: error: " << service.status().message() << "\n";
    return cli::kExitUsage;
  }
  auto stats = (*service)->Run(stop_requested);
  if (!stats.ok()) {
    std::cerr << "taxi-worker: error: " << stats.status().message() << "\n";
    return cli::kExitFailure;
  }
  const WorkerStats& s = *stats;
  const double waiting_share = s.seconds > 0 ? s.seconds_waiting / s.seconds : 0.0;
  if (json) {
    nlohmann::ordered_json report;
    report["worker"] = (*service)->id();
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
    std::cout << report.dump() << std::endl;
  }
  spdlog::info(fmt::runtime("worker {}: {} ({} pushes, {} applied, {} stale; waited on the "
                            "learner {:.0f}% of {:.2f} s)"),
               (*service)->id(), s.stop_reason, s.pushes, s.applied, s.rejected_stale,
               100.0 * waiting_share, s.seconds);
  std::fflush(stdout);
  return s.stop_reason == "gave up" ? cli::kExitFailure : cli::kExitOk;
}
