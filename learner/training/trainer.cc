#include "learner/training/trainer.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "common/base/format.h"
#include "learner/training/a2c_step.h"

#ifndef TAXIRL_VERSION
#define TAXIRL_VERSION "unknown"
#endif

namespace taxirl {
namespace {

double SecondsBetween(std::chrono::steady_clock::time_point from,
                      std::chrono::steady_clock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

// The `key = value` lines of a config text as a JSON object (values as written).
nlohmann::ordered_json OptionsObject(const std::string& config_text) {
  nlohmann::ordered_json object = nlohmann::ordered_json::object();
  std::istringstream in(config_text);
  std::string line;
  while (std::getline(in, line)) {
    const size_t equals = line.find('=');
    if (line.empty() || line[0] == '#' || equals == std::string::npos) continue;
    auto trim = [](std::string text) {
      const size_t first = text.find_first_not_of(" \t\"");
      const size_t last = text.find_last_not_of(" \t\"");
      return first == std::string::npos ? std::string() : text.substr(first, last - first + 1);
    };
    object[trim(line.substr(0, equals))] = trim(line.substr(equals + 1));
  }
  return object;
}

std::optional<double> MeanOrNothing(double sum, int64_t count) {
  if (count == 0) return std::nullopt;
  return sum / static_cast<double>(count);
}

// Whether `path` names something; a file system that cannot say is an error, not "no".
Result<bool> PathExists(const std::string& path) {
  std::error_code error;
  const bool exists = std::filesystem::exists(path, error);
  if (error) return Status::IoError(path + ": " + error.message());
  return exists;
}

}  // namespace

std::string InProcessActorId(size_t k) { return "worker-" + std::to_string(k); }

// The checkpoint's name of the in-process turn: the next actor's index in its first word.
constexpr char kNextActor[] = "in-process/next-actor";

Trainer::Trainer(const TrainOptions& options, const TrainerOptions& trainer)
    : options_(options),
      trainer_(trainer),
      server_(std::make_unique<ParameterServer>(ParameterServerOptions::From(options))),
      eval_net_(std::make_unique<ActorCriticNet>(options.network_shape(), 1)) {
  if (LearnsFromExperience(options.algorithm)) impala_ = std::make_unique<ImpalaLearner>(options);
}

Trainer::~Trainer() { StopCheckThread(); }

Result<std::unique_ptr<Trainer>> Trainer::Create(const TrainOptions& options,
                                                 const TrainerOptions& trainer) {
  if (Status status = options.Validate(); !status.ok()) return status;
  if (!(trainer.checkpoint_interval_seconds >= 0)) {
    return Status::InvalidArgument("checkpoint-interval: required >= 0 seconds");
  }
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
    metrics_path_ = metrics;
    metrics_.open(metrics, resumed_ ? std::ios::app : std::ios::trunc);
    if (!metrics_) return Status::IoError("metrics: cannot open " + metrics + " for writing");
  }
  const std::string now = UtcTimestamp(std::chrono::system_clock::now());
  nlohmann::ordered_json head;
  if (resumed_) {
    head["event"] = "resume";
    head["time"] = now;
    head["seconds"] = seconds_before_resume_;
    head["env_steps"] = server_->counters().env_steps;
    head["updates"] = server_->counters().updates;
  } else {
    head["event"] = "start";
    head["taxirl_version"] = TAXIRL_VERSION;
    head["algorithm"] = AlgorithmName(options_.algorithm);
    head["game"] = GameName(options_.game.game);
    head["seed"] = options_.seed;
    head["mode"] = trainer_.description.mode;
    head["program"] = trainer_.description.program;
    head["run_dir"] = trainer_.run_dir.empty() ? nlohmann::ordered_json(nullptr)
                                               : nlohmann::ordered_json(trainer_.run_dir);
    head["time"] = now;
    head["options"] = OptionsObject(trainer_.config_text);
  }
  WriteMetricsLine(head);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    checked_.run_dir = trainer_.run_dir;
    checked_.checkpoint = checkpoint_;
    checked_.resumed = resumed_;
    checked_.score.score = NAN;
    checked_.score.gap = NAN;
    checked_.score.optimal_score = server_->scorer().optimal_score();
  }
  last_checkpoint_ = Clock::now();
  return Status::Ok();
}

Status Trainer::Resume() {
  auto checkpoint = LoadCheckpoint(
      checkpoint_,
      CheckpointExpectations{.game = options_.game, .shape = options_.network_shape()});
  if (!checkpoint.ok()) return checkpoint.status();
  if (checkpoint->algorithm != options_.algorithm) {
    return Status::InvalidArgument(
        "resume: " + checkpoint_ + " was trained with --algo " +
        std::string(AlgorithmName(checkpoint->algorithm)) + "; required the run's algorithm, " +
        std::string(AlgorithmName(options_.algorithm)) + " (give --algo " +
        std::string(AlgorithmName(checkpoint->algorithm)) + " to continue it)");
  }
  ParameterServerState state;
  state.weights = std::move(checkpoint->weights);
  state.optimizer_state = std::move(checkpoint->optimizer.state);
  state.optimizer_steps = checkpoint->optimizer.steps;
  state.version = checkpoint->weight_version;
  const CheckpointCounters& c = checkpoint->counters;
  state.counters.env_steps = c.env_steps;
  state.counters.episodes = c.episodes;
  state.counters.episode_return_sum = c.episode_return_sum;
  state.counters.updates = c.updates;
  state.counters.rejected_stale = c.rejected_stale;
  state.counters.rejected_invalid = c.rejected_invalid;
  if (Status status = server_->RestoreState(std::move(state)); !status.ok()) return status;
  resumed_actor_state_ = std::move(checkpoint->rng_states);
  resumed_ = true;
  updates_at_last_check_ = c.updates;
  episodes_at_last_check_ = c.episodes;
  returns_at_last_check_ = c.episode_return_sum;
  seconds_at_last_check_ = c.seconds;
  std::lock_guard<std::mutex> lock(mutex_);
  seconds_before_resume_ = c.seconds;
  env_steps_at_start_ = c.env_steps;
  spdlog::info(fmt::runtime("trainer: resumed {} at version {} ({} env steps, {:.1f} s)"),
               checkpoint_, checkpoint->weight_version, c.env_steps, c.seconds);
  return Status::Ok();
}

void Trainer::Start() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!started_) started_ = Clock::now();
  if (!last_applied_) last_applied_ = started_;
}

void Trainer::SetPeers(const PeerCounters& peers) {
  std::lock_guard<std::mutex> lock(mutex_);
  peers_ = peers;
}

ApplyResult Trainer::Apply(const RolloutGradient& update, int64_t version,
                           const std::string& worker) {
  const ApplyResult result = server_->Apply(update, version);
  if (!result.accepted()) {
    Refused(result.reason);
    return result;
  }
  refused_in_a_row_ = 0;
  last_applied_ = Clock::now();
  if (!worker.empty()) worker_steps_[worker] += update.env_steps;
  gradient_norm_sum_ += result.gradient_norm;
  ++gradient_norms_;
  if (std::isfinite(update.policy_loss) && std::isfinite(update.entropy)) {
    policy_loss_sum_ += update.policy_loss;
    entropy_sum_ += update.entropy;
    ++policy_losses_;
  }
  if (std::isfinite(update.value_loss)) {
    value_loss_sum_ += update.value_loss;
    ++value_losses_;
  }
  return result;
}

void Trainer::Refused(std::string_view reason) {
  ++refused_in_a_row_;
  last_refusal_.assign(reason);  // reuses its capacity: no allocation per refusal once warm
}

bool Trainer::CannotLearn(Clock::time_point now, std::string* why) const {
  if (refused_in_a_row_ < trainer_.cannot_learn_refusals) return false;
  const double idle = last_applied_ ? SecondsBetween(*last_applied_, now) : 0.0;
  if (trainer_.cannot_learn_seconds > 0 && idle < trainer_.cannot_learn_seconds) return false;
  char text[256];
  std::snprintf(text, sizeof text,
                "the last %" PRId64 " gradients were all refused, none applied for %.1f s",
                refused_in_a_row_, idle);
  *why = std::string(text) + " (the last: " + last_refusal_ +
         "). Likely causes: a learning rate too high (--learning-rate, now " +
         ShortNumber(options_.learning_rate) +
         ") or rewards too large (--step-reward, --delivery-reward, --illegal-reward) make the "
         "network's outputs overflow; a network too large (--hidden) makes its gradients exceed "
         "what the learner takes";
  return true;
}

double Trainer::SecondsAt(Clock::time_point at) const {
  if (!started_) return seconds_before_resume_;
  const Clock::time_point end = stopped_ ? std::min(*stopped_, at) : at;
  return seconds_before_resume_ + SecondsBetween(*started_, end);
}

bool Trainer::Periodic() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!checked_.stop_reason.empty()) return true;
  }
  if (CheckDue()) Check();
  const TrainingCounters counters = server_->counters();
  const auto now = Clock::now();
  std::string reason;
  std::optional<ParameterServerState> solved;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (options_.stop_when_solved == StopWhenSolved::kYes && checked_.evaluations > 0 &&
        checked_.score.solved) {
      reason = "solved";
      solved = std::move(solved_state_);
      solved_state_.reset();
    } else if (options_.max_steps > 0 && counters.env_steps >= options_.max_steps) {
      reason = "max-steps";
    } else if (options_.max_seconds > 0 && started_ && SecondsAt(now) >= options_.max_seconds) {
      reason = "max-seconds";
    } else if (std::string why; CannotLearn(now, &why)) {
      reason = kCannotLearn;
      checked_.stop_detail = why;
      spdlog::error(fmt::runtime("trainer: cannot learn: {}"), why);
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
  if (CheckInFlight()) return false;
  const int64_t updates = server_->counters().updates;
  const int64_t interval = options_.updates_per_check();
  if (updates_at_last_check_ >= 0 && updates - updates_at_last_check_ < interval) return false;
  if (updates_at_last_check_ < 0 && updates == 0) return false;
  std::lock_guard<std::mutex> lock(mutex_);
  // The run stops at the first solved check: a later one must not replace its score.
  if (options_.stop_when_solved == StopWhenSolved::kYes && checked_.evaluations > 0 &&
      checked_.score.solved) {
    return false;
  }
  if (updates_at_last_check_ < 0 || trainer_.max_check_share <= 0) return true;
  constexpr double kCheckAllowanceSeconds = 0.02;
  const double live = started_ ? SecondsBetween(*started_, Clock::now()) : 0.0;
  return checked_.evaluation_seconds <= kCheckAllowanceSeconds + trainer_.max_check_share * live;
}

bool Trainer::CheckInFlight() const {
  std::lock_guard<std::mutex> lock(check_mutex_);
  return check_in_flight_;
}

void Trainer::Check() {
  CheckSnapshot snapshot = TakeCheckSnapshot();
  {
    std::lock_guard<std::mutex> lock(check_mutex_);
    if (trainer_.checks_on_own_thread && !check_thread_quit_) {
      if (!check_thread_.joinable()) check_thread_ = std::thread(&Trainer::CheckThreadLoop, this);
      posted_check_ = std::move(snapshot);
      check_in_flight_ = true;
      check_changed_.notify_all();
      return;
    }
  }
  ScoreAndPublish(std::move(snapshot));
}

Trainer::CheckSnapshot Trainer::TakeCheckSnapshot() {
  const auto begin = Clock::now();
  CheckSnapshot snapshot;
  snapshot.state = server_->SaveState();
  snapshot.learning_rate = server_->learning_rate();
  const TrainingCounters& counters = snapshot.state.counters;
  const int64_t episodes = counters.episodes - episodes_at_last_check_;
  const double returns = counters.episode_return_sum - returns_at_last_check_;
  snapshot.sampled_return =
      episodes > 0 ? std::optional<double>(returns / static_cast<double>(episodes)) : std::nullopt;
  snapshot.policy_loss = MeanOrNothing(policy_loss_sum_, policy_losses_);
  snapshot.entropy = MeanOrNothing(entropy_sum_, policy_losses_);
  snapshot.value_loss = MeanOrNothing(value_loss_sum_, value_losses_);
  snapshot.gradient_norm = MeanOrNothing(gradient_norm_sum_, gradient_norms_);
  updates_at_last_check_ = counters.updates;
  episodes_at_last_check_ = counters.episodes;
  returns_at_last_check_ = counters.episode_return_sum;
  policy_loss_sum_ = value_loss_sum_ = entropy_sum_ = gradient_norm_sum_ = 0.0;
  policy_losses_ = value_losses_ = gradient_norms_ = 0;
  snapshot.taken = Clock::now();
  double seconds = 0.0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    seconds = SecondsAt(snapshot.taken);
  }
  const double interval = seconds - seconds_at_last_check_;
  seconds_at_last_check_ = seconds;
  for (auto& [worker, steps] : worker_steps_) {
    snapshot.worker_steps_per_second[worker] =
        interval > 0 ? static_cast<double>(steps) / interval : 0.0;
    steps = 0;
  }
  snapshot.copy_seconds = SecondsBetween(begin, Clock::now());
  return snapshot;
}

void Trainer::ScoreAndPublish(CheckSnapshot snapshot) {
  const auto begin = Clock::now();
  eval_net_->mutable_parameters() = snapshot.state.weights;
  const NetworkPolicies policies = ComputePolicies(eval_net_.get(), options_.masking);
  const PolicyScore score = server_->scorer().ScoreDeterministic(policies.greedy);
  const double stochastic = server_->scorer().ScoreStochastic(policies.probabilities).score;
  TrainingStats now;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    checked_.score = score;
    checked_.stochastic_score = stochastic;
    ++checked_.evaluations;
    checked_.sampled_return = snapshot.sampled_return;
    checked_.policy_loss = snapshot.policy_loss;
    checked_.entropy = snapshot.entropy;
    checked_.value_loss = snapshot.value_loss;
    checked_.gradient_norm = snapshot.gradient_norm;
    checked_.worker_steps_per_second = std::move(snapshot.worker_steps_per_second);
    checked_.evaluation_seconds += snapshot.copy_seconds + SecondsBetween(begin, Clock::now());
    now = StatsAt(snapshot.state.counters, snapshot.state.version, snapshot.learning_rate,
                  snapshot.taken);
    if (trainer_.checks_on_own_thread && score.solved && !solved_state_ &&
        options_.stop_when_solved == StopWhenSolved::kYes) {
      solved_state_ = std::move(snapshot.state);
    }
  }
  WriteMetricsLine(MetricsCheckLine(now));
  if (trainer_.progress_seconds > 0 &&
      now.seconds - last_progress_seconds_ >= trainer_.progress_seconds) {
    last_progress_seconds_ = now.seconds;
    std::fprintf(stderr, "%s\n", ProgressLine(now).c_str());
  }
}

void Trainer::CheckThreadLoop() {
  std::unique_lock<std::mutex> lock(check_mutex_);
  while (true) {
    check_changed_.wait(lock, [this] { return posted_check_.has_value() || check_thread_quit_; });
    if (!posted_check_) return;  // told to quit, nothing left to score
    CheckSnapshot snapshot = std::move(*posted_check_);
    posted_check_.reset();
    lock.unlock();
    ScoreAndPublish(std::move(snapshot));
    lock.lock();
    check_in_flight_ = false;
  }
}

void Trainer::StopCheckThread() {
  {
    std::lock_guard<std::mutex> lock(check_mutex_);
    check_thread_quit_ = true;
    check_changed_.notify_all();
  }
  // The thread scores what was posted before it returns.
  if (check_thread_.joinable()) check_thread_.join();
}

void Trainer::WriteMetricsLine(const nlohmann::ordered_json& line) {
  std::string text = line.dump();
  if (metrics_.is_open() && !metrics_failed_) {
    metrics_ << text << "\n";
    metrics_.flush();
    if (!metrics_) {
      // A full disk must not cut the file without a word: said once; the training
      // matters more than its log, so it goes on (the history still has the line).
      metrics_failed_ = true;
      const std::string error = "metrics: writing " + metrics_path_ + " failed (" +
                                std::strerror(errno) +
                                "); the run goes on without its metrics file";
      spdlog::error(fmt::runtime("trainer: {}"), error);
      std::lock_guard<std::mutex> lock(mutex_);
      checked_.metrics_error = error;
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  history_.push_back(std::move(text));
}

void Trainer::Stop(const std::string& reason) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (checked_.finished) return;
    if (checked_.stop_reason.empty()) checked_.stop_reason = reason;
    if (!stopped_) stopped_ = Clock::now();
  }
  StopCheckThread();
  if (server_->counters().updates != updates_at_last_check_) Check();
  std::lock_guard<std::mutex> lock(mutex_);
  checked_.finished = true;
}

Status Trainer::WriteCheckpoint() {
  ParameterServerState state = server_->SaveState();
  const TrainingCounters& c = state.counters;
  const CheckpointCounters counters{c.env_steps,      c.episodes,         c.updates,
                                    c.rejected_stale, c.rejected_invalid, c.episode_return_sum,
                                    stats().seconds};
  const Checkpoint checkpoint =
      MakeCheckpoint(options_, std::move(state.weights), std::move(state.optimizer_state),
                     state.optimizer_steps, state.version, counters, SaveActors());
  Status saved = SaveCheckpoint(checkpoint, checkpoint_);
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
    const std::string report = ReportJson(options_, trainer_.description, stats()).dump(2) + "\n";
    if (Status status = WriteTextFile(RunPaths{trainer_.run_dir}.report(), report); !status.ok()) {
      spdlog::error(fmt::runtime("trainer: report: {}"), status.message());
      if (result.ok()) result = status;
    }
  }
  return result;
}

std::vector<NamedRngState> Trainer::SaveActors() {
  std::vector<NamedRngState> named;
  if (!actors_.empty()) named.push_back({kNextActor, {next_actor_, 0, 0, 0}});
  for (size_t k = 0; k < actors_.size(); ++k) {
    for (NamedRngState& state : actors_[k]->SaveState()) {
      state.name = InProcessActorId(k) + "/" + state.name;
      named.push_back(std::move(state));
    }
  }
  return named;
}

Status Trainer::RestoreActors() {
  if (!resumed_) return Status::Ok();
  if (resumed_actor_state_.empty()) {
    spdlog::warn(
        "trainer: the checkpoint holds no state of in-process actors (a distributed run's); "
        "the actors start from their seeds");
    return Status::Ok();
  }
  for (size_t k = 0; k < actors_.size(); ++k) {
    const std::string prefix = InProcessActorId(k) + "/";
    std::vector<NamedRngState> own;
    for (const NamedRngState& state : resumed_actor_state_) {
      if (state.name.rfind(prefix, 0) == 0) {
        own.push_back({state.name.substr(prefix.size()), state.state});
      }
    }
    if (own.empty()) {
      return Status::InvalidArgument("resume: " + checkpoint_ + " holds no state of actor " +
                                     InProcessActorId(k) +
                                     "; required as many --workers as the "
                                     "run had");
    }
    if (Status status = actors_[k]->RestoreState(own); !status.ok()) return status;
  }
  for (const NamedRngState& state : resumed_actor_state_) {
    if (state.name != kNextActor) continue;
    if (state.state[0] >= actors_.size()) {
      return Status::InvalidArgument("resume: " + checkpoint_ + " says actor " +
                                     std::to_string(state.state[0]) + " is next; required one of " +
                                     std::to_string(actors_.size()) + " actors");
    }
    next_actor_ = static_cast<size_t>(state.state[0]);
  }
  return Status::Ok();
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
        step.Add(InProcessActorId(k), push, version, Clock::now());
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
  if (impala_ == nullptr) {
    std::fprintf(stderr, "Trainer::ApplyExperience: %s does not learn from experience\n",
                 std::string(AlgorithmName(options_.algorithm)).c_str());
    std::abort();
  }
  server_->CopyWeights(&learner_weights_);
  impala_->ComputeGradient(std::span<const float>(learner_weights_.data(), learner_weights_.size()),
                           batch, &experience_update_);
  return Apply(experience_update_, version, worker);
}

Result<TrainingStats> Trainer::RunTurns(
    const std::function<std::optional<ApplyResult>(size_t)>& turn,
    const std::atomic<bool>* interrupted) {
  if (actors_.empty()) return Status::InvalidArgument("workers: required at least one, got 0");
  const int count = static_cast<int>(actors_.size());
  SetPeers({.workers_alive = count, .workers_seen = count});
  Start();
  next_actor_ = 0;
  if (Status status = RestoreActors(); !status.ok()) {
    actors_.clear();
    return status;
  }
  while (!(interrupted != nullptr && interrupted->load())) {
    const size_t k = next_actor_;
    next_actor_ = (k + 1) % actors_.size();
    const std::optional<ApplyResult> applied = turn(k);
    if (!applied) continue;
    if (!applied->accepted() && refused_in_a_row_ == 1) {
      // In one process nothing is stale: only a diverged (non-finite) gradient lands here.
      // Said once per run of refusals: the cannot-learn rule ends a long one.
      spdlog::warn(fmt::runtime("trainer: update rejected: {}"), applied->reason);
    }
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
  return StatsAt(counters, version, rate, Clock::now());
}

TrainingStats Trainer::StatsAt(const TrainingCounters& counters, int64_t version,
                               double learning_rate, Clock::time_point at) const {
  TrainingStats stats = checked_;
  stats.version = version;
  stats.env_steps = counters.env_steps;
  stats.episodes = counters.episodes;
  stats.updates = counters.updates;
  stats.rejected_stale = counters.rejected_stale;
  stats.rejected_invalid = counters.rejected_invalid + peers_.rejected_undecodable;
  stats.workers_alive = peers_.workers_alive;
  stats.workers_seen = peers_.workers_seen;
  stats.malformed_frames = peers_.malformed_frames;
  stats.pushes = peers_.pushes;
  stats.a2c_left_out = peers_.a2c_left_out;
  stats.rejected_outlier = peers_.rejected_outlier;
  stats.rejected_implausible = peers_.rejected_implausible;
  stats.registrations_refused = peers_.registrations_refused;
  stats.refused_handshakes = peers_.refused_handshakes;
  stats.learning_rate = learning_rate;
  stats.seconds = SecondsAt(at);
  if (started_) {
    const double live = SecondsAt(at) - seconds_before_resume_;
    stats.steps_per_second =
        live > 0 ? static_cast<double>(counters.env_steps - env_steps_at_start_) / live : 0.0;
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

std::vector<std::string> Trainer::MetricsHistory() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return history_;
}

}  // namespace taxirl
