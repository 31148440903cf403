#include "deploy/cli/launcher.h"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/cli.h"
#include "common/processor_affinity.h"
#include "common/random.h"
#include "common/stop_signal.h"
#include "common/train_flags.h"
#include "common/transport.h"
#include "common/wire_codec.h"
#include "learner/learner_service.h"
#include "learner/run_folder.h"

namespace taxirl::launcher {
namespace {

using Clock = std::chrono::steady_clock;

// How often the progress line asks the learner for its stats, and how long it waits.
constexpr std::chrono::milliseconds kProgressPeriod{250};
constexpr std::chrono::milliseconds kStatsTimeout{200};
// Without a terminal a progress line is printed this rarely (a log, not an animation).
constexpr std::chrono::seconds kLogProgressPeriod{2};
// After the learner exits, workers have this long to hear Stop and exit by themselves;
// then SIGTERM, and after the same again SIGKILL.
constexpr std::chrono::seconds kWorkerGrace{5};
// After an interrupt the learner has this long to finish its report.
constexpr std::chrono::seconds kLearnerGrace{10};

struct Child {
  std::string name;
  pid_t pid = -1;
  std::optional<int> status;  // wait status once reaped
};

std::string Describe(int status) {
  if (WIFEXITED(status)) return "exit " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("signal ") + strsignal(WTERMSIG(status));
  return "status " + std::to_string(status);
}

Result<pid_t> Spawn(const std::string& program, const std::vector<std::string>& args) {
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(program.c_str()));
  for (const std::string& arg : args) argv.push_back(const_cast<char*>(arg.c_str()));
  argv.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) return Status::IoError("fork: " + std::string(std::strerror(errno)));
  if (pid == 0) {
    // The child dies with the launcher, however the launcher ends.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    // An early Ctrl-C must not kill the program before it can tell its workers.
    BlockStopSignalsForExec();
    execv(program.c_str(), argv.data());
    std::fprintf(stderr, "taxi train: cannot run %s: %s\n", program.c_str(), std::strerror(errno));
    _exit(127);
  }
  return pid;
}

// Reaps whatever has exited; true when `child` has.
bool Reap(Child* child) {
  if (child->status) return true;
  int status = 0;
  const pid_t done = waitpid(child->pid, &status, WNOHANG);
  if (done == child->pid) child->status = status;
  return child->status.has_value();
}

// Waits until every child in `children` has exited or `deadline` passes.
bool WaitAll(std::vector<Child*> children, Clock::time_point deadline) {
  while (true) {
    bool all = true;
    for (Child* child : children) all = Reap(child) && all;
    if (all) return true;
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

void SignalAll(const std::vector<Child*>& children, int signal_number) {
  for (Child* child : children) {
    if (!Reap(child)) kill(child->pid, signal_number);
  }
}

// Ends every child: SIGTERM, then SIGKILL, always reaped.
void Terminate(const std::vector<Child*>& children) {
  SignalAll(children, SIGTERM);
  if (WaitAll(children, Clock::now() + kWorkerGrace)) return;
  SignalAll(children, SIGKILL);
  WaitAll(children, Clock::now() + std::chrono::hours(1));
}

std::string FindProgram(const std::string& program_dir, const std::string& name,
                        const std::string& build_folder) {
  std::vector<std::filesystem::path> candidates;
  if (!program_dir.empty()) {
    candidates.push_back(std::filesystem::path(program_dir) / name);
  } else {
    std::error_code error;
    const auto self = std::filesystem::read_symlink("/proc/self/exe", error);
    if (!error) {
      candidates.push_back(self.parent_path() / name);
      candidates.push_back(self.parent_path().parent_path() / build_folder / name);
    }
  }
  for (const auto& candidate : candidates) {
    if (access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return "";
}

// The run's config: the training options and the worker count, a file both the learner
// (`--config`) and `taxi train --config` read back.
std::string RunConfig(const TrainOptions& options, int workers) {
  TrainOptions copy = options;
  CLI::App app;
  AddTrainOptions(&app, &copy);
  return cli::EffectiveOptions(app) + "workers = " + std::to_string(workers) + "\n";
}

class ProgressDisplay {
 public:
  ProgressDisplay(const std::string& endpoint, const std::string& run_dir)
      : terminal_(isatty(STDERR_FILENO)), run_dir_(run_dir) {
    auto client = ConnectZmqClient(endpoint);
    if (client.ok()) client_ = std::move(*client);
  }
  ~ProgressDisplay() {
    if (terminal_ && drawn_) std::fprintf(stderr, "\n");
  }

  void Update() {
    if (!client_) return;
    const auto now = Clock::now();
    if (now - last_asked_ < kProgressPeriod) return;
    last_asked_ = now;
    wire::Envelope envelope;
    envelope.mutable_stats_request();
    if (!client_->Send(EncodeEnvelope(&envelope)).ok()) return;
    const auto deadline = now + kStatsTimeout;
    while (Clock::now() < deadline) {
      auto frame = client_->Receive(
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()));
      if (!frame.ok() || !frame->has_value()) return;
      if (!DecodeEnvelope(**frame, &envelope).ok() || !envelope.has_stats_reply()) continue;
      Draw(envelope.stats_reply());
      return;
    }
  }

 private:
  void Draw(const wire::StatsReply& stats) {
    // Nothing to show before the first exact check; the report follows the last one.
    if (stats.evaluations() == 0 || stats.finished()) return;
    TrainingStats progress = StatsFromWire(stats);
    progress.run_dir = run_dir_;
    const std::string line = taxirl::ProgressLine(progress);
    if (terminal_) {
      std::fprintf(stderr, "\r\033[K%s", line.c_str());
      drawn_ = true;
    } else if (Clock::now() - last_logged_ >= kLogProgressPeriod) {
      std::fprintf(stderr, "%s\n", line.c_str());
      last_logged_ = Clock::now();
    }
    std::fflush(stderr);
  }

  bool terminal_;
  std::string run_dir_;
  bool drawn_ = false;
  std::unique_ptr<ClientTransport> client_;
  Clock::time_point last_asked_{};
  Clock::time_point last_logged_{};
};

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

  const int processors = AllowedProcessorCount();
  const bool pin = launch.pin && processors > 1;
  int exit_code = cli::kExitOk;
  Child learner{"taxi-learner", -1, std::nullopt};
  std::vector<Child> workers(launch.workers);
  std::vector<Child*> worker_list;
  {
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
    if (launch.resume == ResumeMode::kContinue) args.push_back("--resume");
    if (pin) args.insert(args.end(), {"--cpu", std::to_string(processors - 1)});
    auto pid = Spawn(learner_program, args);
    if (!pid.ok()) {
      std::cerr << "taxi train: " << pid.status().message() << "\n";
      exit_code = cli::kExitFailure;
    } else {
      learner.pid = *pid;
    }
  }
  for (int k = 0; k < launch.workers && exit_code == cli::kExitOk; ++k) {
    workers[k].name = "taxi-worker " + std::to_string(k);
    const uint64_t seed = Rng::DeriveSeed(options.seed, static_cast<uint64_t>(k));
    std::vector<std::string> args = {"--connect", endpoint,
                                     "--seed",    std::to_string(seed),
                                     "--id",      "worker-" + std::to_string(k),
                                     "--quiet",   "--log-level",
                                     "warn",      "--give-up-after",
                                     "30"};
    if (pin) args.insert(args.end(), {"--cpu", std::to_string(k % processors)});
    auto pid = Spawn(worker_program, args);
    if (!pid.ok()) {
      std::cerr << "taxi train: " << pid.status().message() << "\n";
      exit_code = cli::kExitFailure;
      break;
    }
    workers[k].pid = *pid;
    worker_list.push_back(&workers[k]);
  }

  if (exit_code == cli::kExitOk) {
    ProgressDisplay progress(endpoint, launch.run_dir);
    bool asked_to_stop = false;
    std::optional<Clock::time_point> interrupted_at;
    while (!Reap(&learner)) {
      if (interrupted.load() && !asked_to_stop) {
        // The learner stops, reports and tells the workers (a terminal's Ctrl-C reaches
        // them all at once anyway).
        kill(learner.pid, SIGINT);
        asked_to_stop = true;
        interrupted_at = Clock::now();
      }
      if (interrupted_at && Clock::now() - *interrupted_at > kLearnerGrace) {
        Terminate({&learner});
        break;
      }
      // Workers that exit 0 were told to stop by the learner, which is finishing; only
      // when they all failed is the learner left without anyone to train with.
      bool any_worker = false, any_stopped = false;
      for (Child* worker : worker_list) {
        any_worker = !Reap(worker) || any_worker;
        any_stopped = any_stopped || (worker->status && WIFEXITED(*worker->status) &&
                                      WEXITSTATUS(*worker->status) == 0);
      }
      if (!any_worker && any_stopped && !interrupted_at) interrupted_at = Clock::now();
      if (!any_worker && !any_stopped && !asked_to_stop) {
        std::cerr << "\ntaxi train: every worker has exited, stopping the learner\n";
        kill(learner.pid, SIGINT);
        asked_to_stop = true;
        interrupted_at = Clock::now();
        exit_code = cli::kExitFailure;
      }
      progress.Update();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  // Workers stop on the learner's word; whoever did not hear it is ended here.
  if (!WaitAll(worker_list, Clock::now() + kWorkerGrace)) Terminate(worker_list);
  if (learner.pid > 0 && !Reap(&learner)) Terminate({&learner});

  if (learner.status) {
    if (!(WIFEXITED(*learner.status) && WEXITSTATUS(*learner.status) == 0)) {
      std::cerr << "taxi train: taxi-learner ended with " << Describe(*learner.status) << "\n";
      exit_code = cli::kExitFailure;
    }
  }
  for (const Child* worker : worker_list) {
    if (worker->status && !(WIFEXITED(*worker->status) && WEXITSTATUS(*worker->status) == 0)) {
      std::cerr << "taxi train: " << worker->name << " ended with " << Describe(*worker->status)
                << "\n";
    }
  }
  std::error_code ignored;
  std::filesystem::remove_all(folder, ignored);
  return exit_code;
}

}  // namespace taxirl::launcher
