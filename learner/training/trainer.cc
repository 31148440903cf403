#include "learner/training/trainer.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "common/base/json_text.h"
#include "common/base/random.h"
#include "learner/training/a2c_step.h"

namespace taxirl {
namespace {

// The stream of PPO's minibatch orders: far from the actors' 0, 1, ...
constexpr uint64_t kMinibatchStream = 0x6d696e6962617463;  // "minibatc"

double SecondsBetween(Clock::TimePoint from, Clock::TimePoint to) {
  return std::chrono::duration<double>(to - from).count();
}

// Whether `path` names something; a file system that cannot say is an error, not "no".
Result<bool> PathExists(const std::string& path) {
  std::error_code error;
  const bool exists = std::filesystem::exists(path, error);
  if (error) return Status::IoError(path + ": " + error.message());
  return exists;
}

}  // namespace

Trainer::Trainer(const TrainOptions& options, const TrainerOptions& trainer)
    : options_(options),
      trainer_(trainer),
      clock_(trainer.clock),
      server_(std::make_unique<ParameterServer>(ParameterServerOptions::From(options))),
      checks_(std::make_unique<ExactChecks>(
          options_, server_->scorer(), clock_,
          ExactChecks::Schedule{.updates_per_check = options.updates_per_check(),
                                .max_share = trainer.max_check_share},
          trainer.checks_on_own_thread ? ExactChecks::Where::kOwnThread
                                       : ExactChecks::Where::kOwnerThread,
          [this](ExactChecks::Snapshot snapshot, const ExactChecks::Scores& scores) {
            Publish(std::move(snapshot), scores);
          })),
      stop_rules_(options_, {.refusals = trainer.cannot_learn_refusals,
                             .seconds = trainer.cannot_learn_seconds}) {
  if (options.algorithm == Algorithm::kImpala) impala_ = std::make_unique<ImpalaLearner>(options);
  if (options.algorithm == Algorithm::kPpo) ppo_ = std::make_unique<PpoLearner>(options);
  // Its own stream: the actors' seeds are DeriveSeed(seed, k).
  minibatch_seed_ = Rng::DeriveSeed(options.seed, kMinibatchStream);
}

Trainer::~Trainer() { checks_->Stop(); }

Result<std::unique_ptr<Trainer>> Trainer::Create(const TrainOptions& options,
                                                 const TrainerOptions& trainer) {
  if (Status status = options.Validate(); !status.ok()) return status;
  if (!(trainer.checkpoint_interval_seconds >= 0)) {
    return Status::InvalidArgument("checkpoint-interval: required >= 0 seconds");
  }
  if (trainer.clock == nullptr) return Status::InvalidArgument("clock: required one, got none");
  std::unique_ptr<Trainer> created(new Trainer(options, trainer));
  if (Status status = created->Open(); !status.ok()) return status;
  return created;
}

Status Trainer::Open() {
  const RunPaths paths{trainer_.run_dir};
  const bool has_folder = !trainer_.run_dir.empty();
  checkpoint_ =
      options_.checkpoint.empty() && has_folder ? paths.checkpoint() : options_.checkpoint;
  std::string metrics = trainer_.metrics.empty() && has_folder ? paths.metrics() : trainer_.metrics;
  if (has_folder) {
    auto made = MakeRunDir(trainer_.run_dir, RunDirUse::kExisting);
    if (!made.ok()) return made.status();
    const Result<bool> has_checkpoint = PathExists(paths.checkpoint());
    if (!has_checkpoint.ok()) return has_checkpoint.status();
    const Result<bool> has_metrics = PathExists(paths.metrics());
    if (!has_metrics.ok()) return has_metrics.status();
    if (trainer_.resume == ResumeMode::kFresh && (*has_checkpoint || *has_metrics)) {
      return Status::InvalidArgument("run-dir: " + trainer_.run_dir +
                                     " already holds a run; required a new folder, or --resume " +
                                     trainer_.run_dir + " to continue it");
    }
    // A run killed before its first checkpoint has metrics but nothing to continue from:
    // starting it over would truncate them.
    if (trainer_.resume == ResumeMode::kContinue && *has_metrics) {
      const Result<bool> resumable = checkpoint_.empty() ? false : PathExists(checkpoint_);
      if (!resumable.ok()) return resumable.status();
      if (!*resumable) {
        return Status::InvalidArgument(
            "resume: " + trainer_.run_dir + " holds no checkpoint (the run stopped before it " +
            "wrote one), so it cannot continue; its metrics.jsonl is kept. Required a run with " +
            "a checkpoint, or a new --run-dir to start over");
      }
    }
    if (!trainer_.config_text.empty() && trainer_.config_file == ConfigFile::kWrite) {
      if (Status status = WriteTextFile(paths.config(), trainer_.config_text); !status.ok()) {
        return status;
      }
    }
  }
  if (trainer_.resume == ResumeMode::kContinue && !checkpoint_.empty()) {
    const Result<bool> exists = PathExists(checkpoint_);
    if (!exists.ok()) return exists.status();
    if (*exists) {
      if (Status status = Resume(); !status.ok()) return status;
    }
  }
  if (!metrics.empty()) {
    const MetricsFile mode = resumed() ? MetricsFile::kAppend : MetricsFile::kTruncate;
    if (Status status = metrics_.Open(metrics, mode); !status.ok()) return status;
  }
  const std::string now = UtcTimestamp(std::chrono::system_clock::now());
  if (resumed()) {
    TrainingStats resumed_at;
    resumed_at.seconds = resumed_from_->seconds;
    resumed_at.env_steps = resumed_from_->state.counters.env_steps;
    resumed_at.updates = resumed_from_->state.counters.updates;
    metrics_.Write(MetricsResumeLine(resumed_at, now));
  } else {
    metrics_.Write(MetricsStartLine(options_, trainer_.description, trainer_.run_dir,
                                    trainer_.config_text, now));
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    checked_.run_dir = trainer_.run_dir;
    checked_.checkpoint = checkpoint_;
    checked_.resumed = resumed();
    checked_.score.score = NAN;
    checked_.score.gap = NAN;
    checked_.score.optimal_score = server_->scorer().optimal_score();
  }
  last_checkpoint_ = clock_->Now();
  return Status::Ok();
}

Status Trainer::Resume() {
  Result<SavedRun> saved = LoadRun(checkpoint_, options_);
  if (!saved.ok()) return saved.status();
  ParameterServerState state = std::move(saved->state);
  saved->state.version = state.version;
  saved->state.counters = state.counters;
  if (Status status = server_->RestoreState(std::move(state)); !status.ok()) return status;
  window_.StartAt(saved->state.counters, saved->seconds);
  spdlog::info(fmt::runtime("trainer: resumed {} at version {} ({} env steps, {:.1f} s)"),
               checkpoint_, saved->state.version, saved->state.counters.env_steps, saved->seconds);
  resumed_from_ = std::move(*saved);
  return Status::Ok();
}

void Trainer::Start() {
  const Clock::TimePoint now = clock_->Now();
  stop_rules_.Started(now);
  std::lock_guard<std::mutex> lock(mutex_);
  if (!started_) started_ = now;
}

void Trainer::SetPeers(const PeerCounters& peers) {
  std::lock_guard<std::mutex> lock(mutex_);
  peers_ = peers;
}

ApplyResult Trainer::Apply(const RolloutGradient& update, int64_t version,
                           const std::string& worker) {
  return Record(server_->Apply(update, version), update, worker);
}

ApplyResult Trainer::Record(const ApplyResult& result, const RolloutGradient& update,
                            const std::string& worker) {
  if (!result.accepted()) {
    Refused(result.reason);
    return result;
  }
  stop_rules_.Applied(clock_->Now());
  window_.Applied(update, result.gradient_norm, worker);
  return result;
}

void Trainer::Refused(std::string_view reason) { stop_rules_.Refused(reason); }

double Trainer::SecondsAt(Clock::TimePoint at) const {
  const double before = resumed_from_ ? resumed_from_->seconds : 0.0;
  if (!started_) return before;
  const Clock::TimePoint end = stopped_ ? std::min(*stopped_, at) : at;
  return before + SecondsBetween(*started_, end);
}

bool Trainer::Periodic() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!checked_.stop_reason.empty()) return true;
  }
  if (CheckDue()) Check();
  const TrainingCounters counters = server_->counters();
  const Clock::TimePoint now = clock_->Now();
  std::string reason;
  std::optional<ParameterServerState> solved;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const StopRules::Progress progress{
        .solved = checked_.evaluations > 0 && checked_.score.solved,
        .env_steps = counters.env_steps,
        .seconds = started_ ? std::optional<double>(SecondsAt(now)) : std::nullopt};
    std::string detail;
    reason = stop_rules_.Check(progress, now, &detail);
    if (reason == "solved") {
      solved = std::move(solved_state_);
      solved_state_.reset();
    } else if (reason == kCannotLearn) {
      checked_.stop_detail = detail;
      spdlog::error(fmt::runtime("trainer: cannot learn: {}"), detail);
    }
    if (!reason.empty()) {
      checked_.stop_reason = reason;
      stopped_ = now;
    }
  }
  // The run ends with the model that was scored solved, not the updates after its snapshot.
  if (solved && solved->version != server_->version()) {
    if (Status status = server_->RestoreState(std::move(*solved)); !status.ok()) {
      spdlog::error(fmt::runtime("trainer: keeping the solved model: {}"), status.message());
    }
  }
  if (reason.empty() && trainer_.checkpoint_interval_seconds > 0 && !checkpoint_.empty() &&
      SecondsBetween(last_checkpoint_, now) >= trainer_.checkpoint_interval_seconds) {
    if (Status status = WriteCheckpoint(); !status.ok()) {
      spdlog::warn(fmt::runtime("trainer: checkpoint: {}"), status.message());
    }
    last_checkpoint_ = now;
  }
  return !reason.empty();
}

bool Trainer::CheckDue() const {
  double evaluation_seconds = 0.0, live = 0.0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // The run stops at the first solved check: a later one must not replace its score.
    if (options_.stop_when_solved == StopWhenSolved::kYes && checked_.evaluations > 0 &&
        checked_.score.solved) {
      return false;
    }
    evaluation_seconds = checked_.evaluation_seconds;
    live = started_ ? SecondsBetween(*started_, clock_->Now()) : 0.0;
  }
  return checks_->Due(server_->counters().updates, window_.updates_at_close(), evaluation_seconds,
                      live);
}

void Trainer::Check() {
  const Clock::TimePoint begin = clock_->Now();
  ExactChecks::Snapshot snapshot;
  snapshot.state = server_->SaveState();
  snapshot.learning_rate = server_->learning_rate();
  snapshot.taken = clock_->Now();
  double seconds = 0.0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    seconds = SecondsAt(snapshot.taken);
  }
  snapshot.window = window_.Close(snapshot.state.counters, seconds);
  snapshot.copy_seconds = SecondsBetween(begin, clock_->Now());
  checks_->Run(std::move(snapshot));
}

void Trainer::Publish(ExactChecks::Snapshot snapshot, const ExactChecks::Scores& scores) {
  TrainingStats now;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    checked_.score = scores.greedy;
    checked_.stochastic_score = scores.stochastic;
    ++checked_.evaluations;
    checked_.sampled_return = snapshot.window.sampled_return;
    checked_.policy_loss = snapshot.window.policy_loss;
    checked_.entropy = snapshot.window.entropy;
    checked_.value_loss = snapshot.window.value_loss;
    checked_.gradient_norm = snapshot.window.gradient_norm;
    checked_.worker_steps_per_second = std::move(snapshot.window.worker_steps_per_second);
    checked_.evaluation_seconds += scores.seconds;
    now = StatsAt(snapshot.state.counters, snapshot.state.version, snapshot.learning_rate,
                  snapshot.taken);
    if (trainer_.checks_on_own_thread && scores.greedy.solved && !solved_state_ &&
        options_.stop_when_solved == StopWhenSolved::kYes) {
      solved_state_ = std::move(snapshot.state);
    }
  }
  metrics_.Write(MetricsCheckLine(now));
  if (trainer_.progress_seconds > 0 &&
      now.seconds - last_progress_seconds_ >= trainer_.progress_seconds) {
    last_progress_seconds_ = now.seconds;
    std::fprintf(stderr, "%s\n", ProgressLine(now).c_str());
  }
}

void Trainer::Stop(const std::string& reason) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (checked_.finished) return;
    if (checked_.stop_reason.empty()) checked_.stop_reason = reason;
    if (!stopped_) stopped_ = clock_->Now();
  }
  checks_->Stop();
  if (server_->counters().updates != window_.updates_at_close()) Check();
  std::lock_guard<std::mutex> lock(mutex_);
  checked_.finished = true;
}

Status Trainer::WriteCheckpoint() {
  Status saved = SaveRun(checkpoint_, options_,
                         SavedRun{.state = server_->SaveState(),
                                  .seconds = stats().seconds,
                                  .actor_states = SaveActors(actors_, next_actor_)});
  if (saved.ok()) {
    std::lock_guard<std::mutex> lock(mutex_);
    checked_.last_checkpoint = std::chrono::system_clock::now();
  }
  return saved;
}

Status Trainer::Finish() {
  Status result = Status::Ok();
  if (!checkpoint_.empty()) {
    result = WriteCheckpoint();
    if (!result.ok()) {
      spdlog::error(fmt::runtime("trainer: final checkpoint: {}"), result.message());
      std::lock_guard<std::mutex> lock(mutex_);
      checked_.checkpoint_error = result.message();
    }
  }
  if (!trainer_.run_dir.empty()) {
    const std::string report =
        JsonText(ReportJson(options_, trainer_.description, stats()), 2) + "\n";
    if (Status status = WriteTextFile(RunPaths{trainer_.run_dir}.report(), report); !status.ok()) {
      spdlog::error(fmt::runtime("trainer: report: {}"), status.message());
      if (result.ok()) result = status;
    }
  }
  return result;
}

Result<TrainingStats> Trainer::RunInProcess(std::span<LearningRule* const> actors,
                                            const std::atomic<bool>* interrupted) {
  actors_.assign(actors.begin(), actors.end());
  const bool synchronous = options_.algorithm == Algorithm::kA2c;
  A2cStep step(std::chrono::milliseconds(0));
  RolloutGradient push, mean;
  std::vector<std::string> contributors;
  return RunTurns(
      [&](size_t k) -> std::optional<ApplyResult> {
        const int64_t version = server_->CopyWeights(actors[k]->weights_buffer());
        actors[k]->ComputePush(&push);
        if (!synchronous) return Apply(push, version, InProcessActorId(k));
        step.Add(InProcessActorId(k), push, version, clock_->Now());
        if (k + 1 < actors.size()) return std::nullopt;
        const int64_t oldest = step.Take(&mean, &contributors);
        return Apply(mean, oldest, "");
      },
      interrupted);
}

Result<TrainingStats> Trainer::RunInProcess(std::span<ExperienceSource* const> actors,
                                            const std::atomic<bool>* interrupted) {
  actors_.assign(actors.begin(), actors.end());
  ExperienceBatch batch;
  return RunTurns(
      [&](size_t k) -> std::optional<ApplyResult> {
        const int64_t version = server_->CopyWeights(actors[k]->weights_buffer());
        actors[k]->Collect(&batch);
        return ApplyExperience(batch, version, InProcessActorId(k));
      },
      interrupted);
}

ApplyResult Trainer::ApplyExperience(const ExperienceBatch& batch, int64_t version,
                                     const std::string& worker) {
  const int64_t held = server_->CopyWeights(&learner_weights_);
  const std::span<const float> weights(learner_weights_.data(), learner_weights_.size());
  if (ppo_ != nullptr) {
    // The minibatch order depends on the run's seed and the version only, so that a
    // resumed run shuffles as the uninterrupted one.
    ppo_->Prepare(weights, batch, Rng::DeriveSeed(minibatch_seed_, static_cast<uint64_t>(held)));
    const ApplyResult result =
        server_->ApplySteps(ppo_->Summary(), version, ppo_->num_steps(),
                            [this](const Eigen::VectorXf& at, Eigen::VectorXf* gradient) {
                              ppo_->NextStepGradient(at, gradient);
                            });
    return Record(result, ppo_->Summary(), worker);
  }
  if (impala_ == nullptr) {
    std::fprintf(stderr, "Trainer::ApplyExperience: %s does not learn from experience\n",
                 std::string(AlgorithmName(options_.algorithm)).c_str());
    std::abort();
  }
  impala_->ComputeGradient(weights, batch, &experience_update_);
  return Apply(experience_update_, version, worker);
}

Result<TrainingStats> Trainer::RunTurns(
    const std::function<std::optional<ApplyResult>(size_t)>& turn,
    const std::atomic<bool>* interrupted) {
  if (actors_.empty()) return Status::InvalidArgument("workers: required at least one, got 0");
  next_actor_ = 0;
  if (resumed_from_) {
    Result<size_t> next = RestoreActors(checkpoint_, resumed_from_->actor_states, actors_);
    if (!next.ok()) {
      actors_.clear();
      return next.status();
    }
    next_actor_ = *next;
  }
  // The actors stand for the workers: as many alive, each registered once, their pushes
  // counted as the service counts its workers'.
  PeerCounters peers;
  peers.workers_alive = static_cast<int>(actors_.size());
  peers.workers_seen = static_cast<int64_t>(actors_.size());
  SetPeers(peers);
  Start();
  while (!(interrupted != nullptr && interrupted->load())) {
    const size_t k = next_actor_;
    next_actor_ = (k + 1) % actors_.size();
    ++peers.pushes;
    const std::optional<ApplyResult> applied = turn(k);
    if (!applied) continue;
    if (!applied->accepted() && stop_rules_.refused_in_a_row() == 1) {
      // In one process nothing is stale: only a diverged (non-finite) gradient lands here.
      // Said once per run of refusals: the cannot-learn rule ends a long one.
      spdlog::warn(fmt::runtime("trainer: update rejected: {}"), applied->reason);
    }
    SetPeers(peers);
    if (Periodic()) break;
  }
  Stop("interrupted");
  const Status finished = Finish();
  actors_.clear();
  TrainingStats final_stats = stats();
  if (!finished.ok() && final_stats.checkpoint_error.empty()) return finished;
  return final_stats;
}

TrainingStats Trainer::stats() const {
  const TrainingCounters counters = server_->counters();
  const int64_t version = server_->version();
  const double rate = server_->learning_rate();
  std::lock_guard<std::mutex> lock(mutex_);
  return StatsAt(counters, version, rate, clock_->Now());
}

TrainingStats Trainer::StatsAt(const TrainingCounters& counters, int64_t version,
                               double learning_rate, Clock::TimePoint at) const {
  TrainingStats stats = checked_;
  stats.version = version;
  stats.env_steps = counters.env_steps;
  stats.episodes = counters.episodes;
  stats.updates = counters.updates;
  stats.rejected_stale = counters.rejected_stale;
  stats.rejected_invalid = counters.rejected_invalid;
  AddCounts(peers_, &stats);
  stats.workers_alive = peers_.workers_alive;
  stats.metrics_error = metrics_.error();
  stats.learning_rate = learning_rate;
  stats.seconds = SecondsAt(at);
  if (started_) {
    const double before = resumed_from_ ? resumed_from_->seconds : 0.0;
    const int64_t steps_before = resumed_from_ ? resumed_from_->state.counters.env_steps : 0;
    const double live = stats.seconds - before;
    stats.steps_per_second =
        live > 0 ? static_cast<double>(counters.env_steps - steps_before) / live : 0.0;
  }
  return stats;
}

std::string Trainer::stop_reason() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return checked_.stop_reason;
}

bool Trainer::finished() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return checked_.finished;
}

}  // namespace taxirl
