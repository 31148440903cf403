#include "deploy/cli/launcher.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/base/format.h"
#include "common/base/random.h"
#include "common/cli/cli.h"
#include "common/cli/train_flags.h"
#include "common/process/child_process.h"
#include "common/process/processor_affinity.h"
#include "common/process/stop_signal.h"
#include "deploy/cli/progress_display.h"
#include "learner/training/run_folder.h"

namespace taxirl::launcher {
namespace {

using Clock = std::chrono::steady_clock;

// After the learner exits, workers have this long to hear Stop and exit by themselves;
// then SIGTERM, and after the same again SIGKILL.
constexpr std::chrono::seconds kWorkerGrace{5};
// After an interrupt the learner has this long to finish its report.
constexpr std::chrono::seconds kLearnerGrace{10};
// How often the launcher looks at its children and the progress line while training.
constexpr std::chrono::milliseconds kSupervisePeriod{20};
// A worker that cannot reach the learner for this long exits (its --give-up-after).
constexpr char kWorkerGiveUpSeconds[] = "30";

// The run's config: the training options and the worker count, a file both the learner
// (`--config`) and `taxi train --config` read back.
std::string RunConfig(const TrainOptions& options, int workers) {
  TrainOptions copy = options;
  CLI::App app;
  AddTrainOptions(&app, &copy);
  return cli::EffectiveOptions(app) + "workers = " + std::to_string(workers) + "\n";
}

std::vector<std::string> LearnerArgs(const LaunchOptions& launch, const std::string& config,
                                     const std::string& endpoint) {
  std::vector<std::string> args = {"--config",
                                   config,
                                   "--bind",
                                   endpoint,
                                   "--quiet",
                                   "--log-level",
                                   "warn",
                                   "--progress-interval",
                                   "0",
                                   "--workers",
                                   std::to_string(launch.workers),
                                   "--run-dir",
                                   launch.run_dir};
  if (launch.json) args.push_back("--json");
  if (!launch.http.empty()) args.insert(args.end(), {"--http", launch.http});
  if (launch.http_public) args.push_back("--http-public");
  if (launch.cannot_learn_seconds > 0) {
    args.insert(args.end(), {"--cannot-learn-seconds", ShortNumber(launch.cannot_learn_seconds)});
  }
  if (launch.resume == ResumeMode::kContinue) args.push_back("--resume");
  return args;
}

std::vector<std::string> WorkerArgs(const TrainOptions& options, const LaunchOptions& launch,
                                    const std::string& endpoint, int index) {
  const uint64_t seed = Rng::DeriveSeed(options.seed, static_cast<uint64_t>(index));
  return {"--nice",
          std::to_string(launch.worker_nice),
          "--connect",
          endpoint,
          "--seed",
          std::to_string(seed),
          "--id",
          "worker-" + std::to_string(index),
          "--quiet",
          "--log-level",
          "warn",
          "--give-up-after",
          kWorkerGiveUpSeconds};
}

// The processes of one run. `workers` is sized once, so the pointers stay valid.
struct RunProcesses {
  ChildProcess learner{"taxi-learner", -1, std::nullopt};
  std::vector<ChildProcess> workers;
  std::vector<ChildProcess*> started_workers;
};

// Starts the learner, then the workers; false (after a message) when one cannot start.
bool StartProcesses(const TrainOptions& options, const LaunchOptions& launch,
                    const std::string& learner_program, const std::string& worker_program,
                    const std::string& config, const std::string& endpoint,
                    RunProcesses* processes) {
  // Pinned where there is more than one processor: the learner on the last, worker k on
  // processor k modulo their number (LaunchOptions::pin).
  const int processors = AllowedProcessorCount();
  const bool pin = launch.pin && processors > 1;
  std::vector<std::string> learner_args = LearnerArgs(launch, config, endpoint);
  if (pin) learner_args.insert(learner_args.end(), {"--cpu", std::to_string(processors - 1)});
  auto learner = Spawn(learner_program, learner_args);
  if (!learner.ok()) {
    std::cerr << "taxi train: " << learner.status().message() << "\n";
    return false;
  }
  processes->learner.pid = *learner;
  processes->workers.resize(launch.workers);
  for (int k = 0; k < launch.workers; ++k) {
    ChildProcess& worker = processes->workers[k];
    worker.name = "taxi-worker " + std::to_string(k);
    std::vector<std::string> worker_args = WorkerArgs(options, launch, endpoint, k);
    if (pin) worker_args.insert(worker_args.end(), {"--cpu", std::to_string(k % processors)});
    auto pid = Spawn(worker_program, worker_args);
    if (!pid.ok()) {
      std::cerr << "taxi train: " << pid.status().message() << "\n";
      return false;
    }
    worker.pid = *pid;
    processes->started_workers.push_back(&worker);
  }
  return true;
}

enum class WorkersState {
  kSomeRunning,
  kDoneSomeStopped,  // all exited, some with 0: told to stop by the learner, which finishes
  kDoneAllFailed,    // all exited, none with 0: the learner has no one to train with
};

WorkersState ReapWorkers(const std::vector<ChildProcess*>& workers) {
  bool any_running = false, any_stopped = false;
  for (ChildProcess* worker : workers) {
    any_running = !Reap(worker) || any_running;
    any_stopped = any_stopped || ExitedCleanly(*worker);
  }
  if (any_running) return WorkersState::kSomeRunning;
  return any_stopped ? WorkersState::kDoneSomeStopped : WorkersState::kDoneAllFailed;
}

// Runs until the learner exits (or is ended after the grace that follows a stop), drawing
// the progress line; kExitFailure when every worker failed first.
int Supervise(const std::atomic<bool>& interrupted, const std::string& endpoint,
              const std::string& run_dir, RunProcesses* processes) {
  ChildProcess& learner = processes->learner;
  ProgressDisplay progress(endpoint, run_dir);
  int exit_code = cli::kExitOk;
  bool asked_to_stop = false;
  std::optional<Clock::time_point> stopping_since;
  auto ask_to_stop = [&] {
    // The learner stops, reports and tells the workers (a terminal's Ctrl-C reaches them
    // all at once anyway).
    kill(learner.pid, SIGINT);
    asked_to_stop = true;
    stopping_since = Clock::now();
  };
  while (!Reap(&learner)) {
    if (interrupted.load() && !asked_to_stop) ask_to_stop();
    if (stopping_since && Clock::now() - *stopping_since > kLearnerGrace) {
      Terminate({&learner}, kWorkerGrace);
      break;
    }
    const WorkersState workers = ReapWorkers(processes->started_workers);
    if (workers == WorkersState::kDoneSomeStopped && !stopping_since) {
      stopping_since = Clock::now();
    }
    if (workers == WorkersState::kDoneAllFailed && !asked_to_stop) {
      std::cerr << "\ntaxi train: every worker has exited, stopping the learner\n";
      ask_to_stop();
      exit_code = cli::kExitFailure;
    }
    progress.Update();
    std::this_thread::sleep_for(kSupervisePeriod);
  }
  return exit_code;
}

// Ends whoever is left (workers stop on the learner's word; whoever did not hear it is
// ended here), reaps everyone and names who failed; kExitFailure when the learner did.
int EndProcesses(RunProcesses* processes, int exit_code) {
  ChildProcess& learner = processes->learner;
  if (!WaitAll(processes->started_workers, Clock::now() + kWorkerGrace)) {
    Terminate(processes->started_workers, kWorkerGrace);
  }
  if (learner.pid > 0 && !Reap(&learner)) Terminate({&learner}, kWorkerGrace);
  if (learner.status && !ExitedCleanly(learner)) {
    std::cerr << "taxi train: taxi-learner ended with " << DescribeWaitStatus(*learner.status)
              << "\n";
    exit_code = cli::kExitFailure;
  }
  for (const ChildProcess* worker : processes->started_workers) {
    if (worker->status && !ExitedCleanly(*worker)) {
      std::cerr << "taxi train: " << worker->name << " ended with "
                << DescribeWaitStatus(*worker->status) << "\n";
    }
  }
  return exit_code;
}

}  // namespace

int RunDistributed(const TrainOptions& options, const LaunchOptions& launch) {
  if (launch.workers < 1) {
    std::cerr << "taxi train: --workers: required >= 1, got " << launch.workers << "\n";
    return cli::kExitUsage;
  }
  const std::string learner_program = FindProgram(launch.program_dir, "taxi-learner", "learner");
  const std::string worker_program = FindProgram(launch.program_dir, "taxi-worker", "worker");
  if (learner_program.empty() || worker_program.empty()) {
    std::cerr << "taxi train: cannot find taxi-learner and taxi-worker beside this program"
              << " (or in ../learner and ../worker); use --in-process to train without them\n";
    return cli::kExitFailure;
  }
  char folder_template[] = "/tmp/taxirl-train-XXXXXX";
  if (mkdtemp(folder_template) == nullptr) {
    std::cerr << "taxi train: cannot make a temporary folder: " << std::strerror(errno) << "\n";
    return cli::kExitFailure;
  }
  const std::filesystem::path folder(folder_template);
  const std::string endpoint = "ipc://" + (folder / "learner.sock").string();
  const std::string config = RunPaths{launch.run_dir}.config();
  if (Status written = WriteTextFile(config, RunConfig(options, launch.workers)); !written.ok()) {
    std::cerr << "taxi train: " << written.message() << "\n";
    return cli::kExitFailure;
  }
  const std::atomic<bool>& interrupted = *InstallStopSignalHandlers();

  RunProcesses processes;
  const int exit_code =
      StartProcesses(options, launch, learner_program, worker_program, config, endpoint, &processes)
          ? Supervise(interrupted, endpoint, launch.run_dir, &processes)
          : cli::kExitFailure;
  const int final_code = EndProcesses(&processes, exit_code);
  std::error_code ignored;
  std::filesystem::remove_all(folder, ignored);
  return final_code;
}

}  // namespace taxirl::launcher
