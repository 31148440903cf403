#include "learner/learner_service.h"

#include <spdlog/spdlog.h>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include "common/checkpoint.h"
#include "common/wire_codec.h"

namespace taxirl {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsBetween(Clock::time_point from, Clock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

wire::Ack::Verdict ToVerdict(ApplyVerdict verdict) {
  switch (verdict) {
    case ApplyVerdict::kAccepted:
      return wire::Ack::VERDICT_APPLIED;
    case ApplyVerdict::kStale:
      return wire::Ack::VERDICT_STALE;
    case ApplyVerdict::kWrongSize:
    case ApplyVerdict::kNonFinite:
      return wire::Ack::VERDICT_INVALID;
  }
  return wire::Ack::VERDICT_INVALID;
}

// JSON numbers: finite values as %.17g would be noisy; 6 significant digits suffice for a
// report, and a non-finite value (no score yet) becomes null.
std::string JsonNumber(double value) {
  if (!std::isfinite(value)) return "null";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6g", value);
  return buffer;
}

std::string JsonString(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof(buffer), "\\u%04x", c);
      out += buffer;
      continue;
    }
    out += c;
  }
  return out + "\"";
}

}  // namespace

Status LearnerOptions::Validate() const {
  if (bind.empty()) return Status::InvalidArgument("bind: required an endpoint, got nothing");
  if (heartbeat_interval.count() < 1) {
    return Status::InvalidArgument("heartbeat-ms: required >= 1, got " +
                                   std::to_string(heartbeat_interval.count()));
  }
  if (heartbeat_liveness < 1) {
    return Status::InvalidArgument("heartbeat-liveness: required >= 1, got " +
                                   std::to_string(heartbeat_liveness));
  }
  if (!(checkpoint_interval_seconds >= 0)) {
    return Status::InvalidArgument("checkpoint-interval: required >= 0 seconds");
  }
  if (curve_key.empty() != curve_allowed.empty()) {
    return Status::InvalidArgument(
        "curve-key and curve-allowed: required both (CURVE on) or neither, got only one");
  }
  return Status::Ok();
}

void AddLearnerOptions(CLI::App* app, LearnerOptions* options) {
  app->add_option("--bind", options->bind,
                  "Endpoint to listen on: tcp://HOST:PORT (PORT * picks a free one), ipc://PATH")
      ->capture_default_str();
  app->add_option_function<int64_t>(
         "--heartbeat-ms",
         [options](int64_t ms) { options->heartbeat_interval = std::chrono::milliseconds(ms); },
         "Milliseconds between heartbeats, both ways")
      ->check(CLI::PositiveNumber)
      ->default_str(std::to_string(options->heartbeat_interval.count()));
  app->add_option("--heartbeat-liveness", options->heartbeat_liveness,
                  "Missed heartbeats after which a worker is forgotten")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app->add_option("--checkpoint-interval", options->checkpoint_interval_seconds,
                  "Seconds between checkpoints while training (0: only at the end)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app->add_flag("--resume", options->resume, "Resume from --checkpoint when the file exists");
  app->add_option("--metrics", options->metrics,
                  "File for one JSON line per evaluation (default: beside the checkpoint)");
  app->add_option("--curve-key", options->curve_key,
                  "CURVE key pair of the learner (taxi keygen); turns encryption on");
  app->add_option("--curve-allowed", options->curve_allowed,
                  "File of the worker public keys let in (their .pub files, concatenated)");
  app->add_option("--workers", options->launched_workers,
                  "Workers the run is launched with (reported)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app->add_option("--progress-interval", options->progress_seconds,
                  "Seconds between progress lines on stderr (0: none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

LearnerService::LearnerService(const TrainOptions& options, const LearnerOptions& learner,
                               std::unique_ptr<ServerTransport> transport)
    : options_(options),
      learner_(learner),
      transport_(std::move(transport)),
      server_(std::make_unique<ParameterServer>(ParameterServerOptions::From(options))),
      shape_(options.network_shape()) {}

LearnerService::~LearnerService() = default;

Result<std::unique_ptr<LearnerService>> LearnerService::Create(
    const TrainOptions& options, const LearnerOptions& learner,
    std::unique_ptr<ServerTransport> transport) {
  if (Status status = options.Validate(); !status.ok()) return status;
  if (Status status = learner.Validate(); !status.ok()) return status;
  std::unique_ptr<LearnerService> service(
      new LearnerService(options, learner, std::move(transport)));
  if (Status status = service->Start(); !status.ok()) return status;
  return service;
}

Status LearnerService::Start() {
  std::string metrics = learner_.metrics;
  if (metrics.empty() && !options_.checkpoint.empty()) {
    std::filesystem::path path(options_.checkpoint);
    metrics = (path.parent_path() / (path.stem().string() + ".metrics.jsonl")).string();
  }
  if (!metrics.empty()) {
    metrics_.open(metrics, std::ios::app);
    if (!metrics_) return Status::IoError("cannot open the metrics file " + metrics);
  }
  if (learner_.resume && !options_.checkpoint.empty() &&
      std::filesystem::exists(options_.checkpoint)) {
    if (Status status = Resume(); !status.ok()) return status;
  }
  last_checkpoint_ = Clock::now();
  stats_.score.score = NAN;
  stats_.score.gap = NAN;
  stats_.score.optimal_score = server_->scorer().optimal_score();
  spdlog::info(fmt::runtime("learner: {} on {} ({}), listening on {}"),
               AlgorithmName(options_.algorithm), GameName(options_.game.game), shape_.Describe(),
               transport_->endpoint());
  return Status::Ok();
}

Result<LearnerStats> LearnerService::Run(const std::atomic<bool>* interrupted) {
  while (true) {
    if (interrupted != nullptr && interrupted->load()) {
      if (Status status = Finish("interrupted"); !status.ok()) return status;
      break;
    }
    auto done = Serve(std::chrono::milliseconds(50));
    if (!done.ok()) return done.status();
    if (*done) {
      if (Status status = Finish(stats().stop_reason); !status.ok()) return status;
      break;
    }
  }
  return stats();
}

Result<bool> LearnerService::Serve(std::chrono::milliseconds timeout) {
  // Never wait longer than a heartbeat: liveness duties run between frames.
  auto received = transport_->Receive(std::min(timeout, learner_.heartbeat_interval));
  if (!received.ok()) return received.status();
  if (received->has_value()) Handle(**received);
  Periodic();
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return !stats_.stop_reason.empty();
}

void LearnerService::Handle(const ServerMessage& message) {
  const PeerId& peer = message.peer;
  if (message.num_frames != 1) {
    CountMalformed(peer, wire::Error::ERROR_MALFORMED,
                   "wanted one frame per message, got " + std::to_string(message.num_frames));
    return;
  }
  if (Status status = DecodeEnvelope(message.payload, &in_); !status.ok()) {
    CountMalformed(peer,
                   status.code() == Status::Code::kFailedPrecondition
                       ? wire::Error::ERROR_PROTOCOL_VERSION
                       : wire::Error::ERROR_MALFORMED,
                   status.message());
    return;
  }
  const bool finished = stats().finished;
  switch (in_.body_case()) {
    case wire::Envelope::kRegister:
      if (finished) return SendStop(peer);
      return HandleRegister(peer, in_.register_());
    case wire::Envelope::kWeightsRequest: {
      Worker* worker = FindWorker(in_.weights_request().worker_id(), peer);
      if (worker == nullptr) {
        return CountMalformed(
            peer, wire::Error::ERROR_NOT_REGISTERED,
            "weights requested by unregistered worker '" + in_.weights_request().worker_id() + "'");
      }
      if (finished) return SendStop(peer);
      out_.Clear();
      const int64_t version = server_->CopyWeights(&weights_);
      EncodeWeights(weights_, static_cast<uint64_t>(version), out_.mutable_weights_reply());
      return Reply(peer, &out_);
    }
    case wire::Envelope::kGradientPush:
      if (finished) {
        if (FindWorker(in_.gradient_push().worker_id(), peer) != nullptr) return SendStop(peer);
      }
      return HandleGradient(peer, in_.gradient_push());
    case wire::Envelope::kHeartbeat: {
      if (FindWorker(in_.heartbeat().worker_id(), peer) == nullptr) {
        return CountMalformed(
            peer, wire::Error::ERROR_NOT_REGISTERED,
            "heartbeat from unregistered worker '" + in_.heartbeat().worker_id() + "'");
      }
      if (finished) return SendStop(peer);
      return;  // FindWorker refreshed its liveness; no answer needed
    }
    case wire::Envelope::kStatsRequest:
      out_.Clear();
      FillStats(out_.mutable_stats_reply());
      return Reply(peer, &out_);
    default:
      return CountMalformed(peer, wire::Error::ERROR_UNEXPECTED,
                            "the learner does not accept message " +
                                std::to_string(static_cast<int>(in_.body_case())));
  }
}

void LearnerService::HandleRegister(const PeerId& peer, const wire::Register& request) {
  if (request.worker_id().empty()) {
    return CountMalformed(peer, wire::Error::ERROR_MALFORMED,
                          "register: wanted a worker id, got an empty one");
  }
  if (request.has_expected_game()) {
    auto game = GameFromWire(request.expected_game());
    if (!game.ok() || game->game != options_.game.game ||
        game->move_success_probability != options_.game.move_success_probability ||
        game->time_limit != options_.game.time_limit) {
      return CountMalformed(peer, wire::Error::ERROR_INCOMPATIBLE,
                            "worker '" + request.worker_id() + "' expects another game; the " +
                                "learner runs " + options_.game.Describe());
    }
  }
  if (request.has_expected_shape()) {
    auto shape = ShapeFromWire(request.expected_shape(), options_.game.game);
    if (!shape.ok() || !(*shape == shape_)) {
      return CountMalformed(peer, wire::Error::ERROR_INCOMPATIBLE,
                            "worker '" + request.worker_id() +
                                "' expects another network; the learner runs " + shape_.Describe());
    }
  }
  const auto now = Clock::now();
  const bool known = workers_.count(request.worker_id()) > 0;
  workers_[request.worker_id()] = Worker{peer, now, now, request.seed()};
  if (!started_) started_ = now;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++stats_.workers_seen;
    stats_.workers_alive = static_cast<int>(workers_.size());
  }
  spdlog::info(fmt::runtime("learner: worker '{}' {} (seed {}), {} alive"), request.worker_id(),
               known ? "registered again" : "registered", request.seed(), workers_.size());

  out_.Clear();
  wire::RegisterReply* reply = out_.mutable_register_reply();
  GameToWire(options_.game, reply->mutable_game());
  ShapeToWire(shape_, reply->mutable_shape());
  TrainOptionsToWire(options_, reply->mutable_train_options());
  reply->set_heartbeat_interval_ms(static_cast<int32_t>(learner_.heartbeat_interval.count()));
  reply->set_heartbeat_liveness(learner_.heartbeat_liveness);
  reply->set_max_staleness(static_cast<uint32_t>(options_.max_staleness));
  Reply(peer, &out_);
}

void LearnerService::HandleGradient(const PeerId& peer, const wire::GradientPush& push) {
  Worker* worker = FindWorker(push.worker_id(), peer);
  if (worker == nullptr) {
    return CountMalformed(peer, wire::Error::ERROR_NOT_REGISTERED,
                          "gradient from unregistered worker '" + push.worker_id() + "'");
  }
  ++worker->pushes;
  Status status = CheckCounters(push.counters());
  if (status.ok()) worker->env_steps += push.counters().env_steps();
  if (status.ok()) status = DecodeGradient(shape_, push, &update_.gradient);
  if (!status.ok()) {
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      ++invalid_;
    }
    return SendAck(peer, wire::Ack::VERDICT_INVALID, status.message(), push.want_weights());
  }
  update_.env_steps = push.counters().env_steps();
  update_.episodes_finished = push.counters().episodes();
  update_.episode_return_sum = push.counters().sum_of_returns();
  if (options_.algorithm == Algorithm::kA2c) return HandleA2cGradient(peer, push);

  const ApplyResult result = server_->Apply(update_, static_cast<int64_t>(push.version()));
  SendAck(peer, ToVerdict(result.verdict), result.reason, push.want_weights());
}

void LearnerService::HandleA2cGradient(const PeerId& peer, const wire::GradientPush& push) {
  const int64_t version = server_->version();
  const int64_t age = version - static_cast<int64_t>(push.version());
  if (age > options_.max_staleness || age < 0) {
    // Hand it to the server anyway, so that the rejection is counted where all are.
    const ApplyResult result = server_->Apply(update_, static_cast<int64_t>(push.version()));
    return SendAck(peer, ToVerdict(result.verdict), result.reason, push.want_weights());
  }
  if (a2c_pending_.count(push.worker_id())) {
    return SendAck(peer, wire::Ack::VERDICT_DUPLICATE,
                   "one gradient per worker per a2c step; this step already has yours",
                   push.want_weights());
  }
  if (a2c_pending_.empty()) {
    a2c_sum_.setZero(update_.gradient.size());
    a2c_batch_ = RolloutGradient();
    a2c_oldest_version_ = static_cast<int64_t>(push.version());
  }
  a2c_sum_ += update_.gradient;
  a2c_batch_.env_steps += update_.env_steps;
  a2c_batch_.episodes_finished += update_.episodes_finished;
  a2c_batch_.episode_return_sum += update_.episode_return_sum;
  a2c_oldest_version_ = std::min(a2c_oldest_version_, static_cast<int64_t>(push.version()));
  a2c_pending_[push.worker_id()] = PendingGradient{push.worker_id(), peer, push.want_weights()};
  MaybeStepA2c();
}

void LearnerService::MaybeStepA2c() {
  if (a2c_pending_.empty()) return;
  for (const auto& [id, worker] : workers_) {
    if (!a2c_pending_.count(id)) return;  // the step waits for every live worker
  }
  a2c_batch_.gradient = a2c_sum_ / static_cast<float>(a2c_pending_.size());
  const ApplyResult result = server_->Apply(a2c_batch_, a2c_oldest_version_);
  auto pending = std::move(a2c_pending_);
  a2c_pending_.clear();
  for (const auto& [id, gradient] : pending) {
    SendAck(gradient.peer, ToVerdict(result.verdict), result.reason, gradient.want_weights);
  }
}

void LearnerService::SendAck(const PeerId& peer, wire::Ack::Verdict verdict,
                             const std::string& reason, bool want_weights) {
  if (verdict != wire::Ack::VERDICT_APPLIED) {
    for (auto& [id, worker] : workers_) worker.rejected += worker.peer == peer;
  }
  out_.Clear();
  wire::Ack* ack = out_.mutable_ack();
  ack->set_verdict(verdict);
  ack->set_reason(reason);
  if (want_weights) {
    const int64_t version = server_->CopyWeights(&weights_);
    EncodeWeights(weights_, static_cast<uint64_t>(version), ack->mutable_weights());
    ack->set_version(static_cast<uint64_t>(version));
  } else {
    ack->set_version(static_cast<uint64_t>(server_->version()));
  }
  Reply(peer, &out_);
}

void LearnerService::SendStop(const PeerId& peer) {
  out_.Clear();
  out_.mutable_stop()->set_reason(stats().stop_reason);
  Reply(peer, &out_);
}

void LearnerService::Reply(const PeerId& peer, wire::Envelope* envelope) {
  EncodeEnvelope(envelope, &frame_);
  SendFrame(peer, frame_);
}

void LearnerService::SendFrame(const PeerId& peer, const std::string& frame) {
  if (Status status = transport_->Send(peer, frame); !status.ok()) {
    spdlog::warn(fmt::runtime("learner: {}"), status.message());
  }
  for (auto& [id, worker] : workers_) {
    if (worker.peer == peer) worker.last_sent = Clock::now();
  }
}

void LearnerService::CountMalformed(const PeerId& peer, wire::Error::Code code,
                                    const std::string& why) {
  int64_t count;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    count = ++malformed_;
  }
  // Log the first and then every power of two: a flood of garbage cannot flood the log.
  if ((count & (count - 1)) == 0) {
    spdlog::warn(fmt::runtime("learner: bad frame #{}: {}"), count, why);
  }
  if (!peer.empty()) SendFrame(peer, EncodeError(code, why));
}

LearnerService::Worker* LearnerService::FindWorker(const std::string& worker_id,
                                                   const PeerId& peer) {
  auto it = workers_.find(worker_id);
  if (it == workers_.end() || it->second.peer != peer) return nullptr;
  it->second.last_heard = Clock::now();
  return &it->second;
}

void LearnerService::Periodic() {
  const auto now = Clock::now();
  const auto silence = learner_.heartbeat_interval * learner_.heartbeat_liveness;
  bool forgot = false;
  for (auto it = workers_.begin(); it != workers_.end();) {
    if (now - it->second.last_heard > silence) {
      spdlog::info(
          fmt::runtime("learner: worker '{}' silent for {} ms, forgotten"), it->first,
          std::chrono::duration_cast<std::chrono::milliseconds>(now - it->second.last_heard)
              .count());
      a2c_pending_.erase(it->first);
      it = workers_.erase(it);
      forgot = true;
    } else {
      ++it;
    }
  }
  if (forgot) {
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      stats_.workers_alive = static_cast<int>(workers_.size());
    }
    if (options_.algorithm == Algorithm::kA2c) MaybeStepA2c();
  }
  PublishWorkers(now);
  for (auto& [id, worker] : workers_) {
    if (now - worker.last_sent >= learner_.heartbeat_interval) {
      out_.Clear();
      out_.mutable_heartbeat()->set_worker_id(id);
      EncodeEnvelope(&out_, &frame_);
      if (Status status = transport_->Send(worker.peer, frame_); !status.ok()) {
        spdlog::warn(fmt::runtime("learner: {}"), status.message());
      }
      worker.last_sent = now;
    }
  }

  if (stats().finished) return;
  const TrainingCounters counters = server_->counters();
  if (counters.updates - std::max<int64_t>(updates_at_last_eval_, 0) >= options_.eval_interval ||
      (updates_at_last_eval_ < 0 && counters.updates > 0)) {
    Evaluate();
  }
  std::string reason;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    if (options_.stop_when_solved == StopWhenSolved::kYes && stats_.score.solved) {
      reason = "solved";
    }
  }
  const double seconds = started_ ? seconds_before_resume_ + SecondsBetween(*started_, now) : 0;
  if (reason.empty() && options_.max_steps > 0 && counters.env_steps >= options_.max_steps) {
    reason = "max-steps";
  }
  if (reason.empty() && options_.max_seconds > 0 && seconds >= options_.max_seconds) {
    reason = "max-seconds";
  }
  if (!reason.empty()) {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.stop_reason = reason;
    stopped_ = now;
  }
  if (learner_.checkpoint_interval_seconds > 0 && !options_.checkpoint.empty() &&
      SecondsBetween(last_checkpoint_, now) >= learner_.checkpoint_interval_seconds) {
    if (Status status = WriteCheckpoint(); !status.ok()) {
      spdlog::warn(fmt::runtime("learner: checkpoint: {}"), status.message());
    }
    last_checkpoint_ = now;
  }
}

void LearnerService::Evaluate() {
  const PolicyScore score = server_->Evaluate();
  const TrainingCounters counters = server_->counters();
  const int64_t episodes = counters.episodes - episodes_at_last_eval_;
  const double returns = counters.episode_return_sum - returns_at_last_eval_;
  updates_at_last_eval_ = counters.updates;
  episodes_at_last_eval_ = counters.episodes;
  returns_at_last_eval_ = counters.episode_return_sum;
  LearnerStats snapshot;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.score = score;
    ++stats_.evaluations;
    if (episodes > 0) stats_.sampled_return = returns / static_cast<double>(episodes);
  }
  snapshot = stats();
  if (learner_.progress_seconds > 0 &&
      snapshot.seconds - last_progress_seconds_ >= learner_.progress_seconds) {
    last_progress_seconds_ = snapshot.seconds;
    wire::StatsReply reply;
    FillStats(&reply);
    std::fprintf(stderr, "%s\n", ProgressLine(reply).c_str());
  }
  if (metrics_.is_open()) {
    metrics_ << "{\"seconds\":" << JsonNumber(snapshot.seconds)
             << ",\"version\":" << snapshot.version << ",\"env_steps\":" << snapshot.env_steps
             << ",\"updates\":" << snapshot.updates << ",\"workers\":" << snapshot.workers_alive
             << ",\"steps_per_second\":" << JsonNumber(snapshot.steps_per_second)
             << ",\"sampled_return\":" << JsonNumber(snapshot.sampled_return)
             << ",\"score\":" << JsonNumber(score.score) << ",\"gap\":" << JsonNumber(score.gap)
             << ",\"optimal_action_share\":" << JsonNumber(score.optimal_action_share)
             << ",\"rejected_stale\":" << snapshot.rejected_stale << "}\n";
    metrics_.flush();
  }
}

Status LearnerService::WriteCheckpoint() {
  ParameterServerState state = server_->SaveState();
  const TrainingCounters& c = state.counters;
  const CheckpointCounters counters{c.env_steps,      c.episodes,         c.updates,
                                    c.rejected_stale, c.rejected_invalid, c.episode_return_sum,
                                    stats().seconds};
  const Checkpoint checkpoint =
      MakeCheckpoint(options_, std::move(state.weights), std::move(state.optimizer_state),
                     state.optimizer_steps, state.version, counters);
  Status saved = SaveCheckpoint(checkpoint, options_.checkpoint);
  if (saved.ok()) {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.last_checkpoint = std::chrono::system_clock::now();
  }
  return saved;
}

Status LearnerService::Resume() {
  auto checkpoint = LoadCheckpoint(options_.checkpoint,
                                   CheckpointExpectations{.game = options_.game, .shape = shape_});
  if (!checkpoint.ok()) return checkpoint.status();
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
  seconds_before_resume_ = c.seconds;
  updates_at_last_eval_ = c.updates;
  episodes_at_last_eval_ = c.episodes;
  returns_at_last_eval_ = c.episode_return_sum;
  spdlog::info(fmt::runtime("learner: resumed {} at version {} ({} env steps)"),
               options_.checkpoint, checkpoint->weight_version, c.env_steps);
  return Status::Ok();
}

Status LearnerService::Finish(const std::string& reason) {
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    if (stats_.finished) return Status::Ok();
    if (stats_.stop_reason.empty()) stats_.stop_reason = reason;
    if (!stopped_) stopped_ = Clock::now();
  }
  const TrainingCounters counters = server_->counters();
  if (counters.updates != updates_at_last_eval_) Evaluate();
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.finished = true;
  }
  const LearnerStats final_stats = stats();
  spdlog::info(fmt::runtime("learner: stopping ({}), telling {} workers"), final_stats.stop_reason,
               workers_.size());
  for (const auto& [id, worker] : workers_) SendStop(worker.peer);
  a2c_pending_.clear();
  const auto drain_end = Clock::now() + learner_.drain;
  while (Clock::now() < drain_end) {
    auto received = transport_->Receive(
        std::chrono::duration_cast<std::chrono::milliseconds>(drain_end - Clock::now()));
    if (!received.ok()) return received.status();
    if (received->has_value()) Handle(**received);
  }
  if (!options_.checkpoint.empty()) {
    if (Status status = WriteCheckpoint(); !status.ok()) {
      spdlog::error(fmt::runtime("learner: final checkpoint: {}"), status.message());
      std::lock_guard<std::mutex> lock(stats_mutex_);
      stats_.checkpoint_error = status.message();
    } else {
      spdlog::info(fmt::runtime("learner: checkpoint written to {}"), options_.checkpoint);
    }
  }
  return Status::Ok();
}

void LearnerService::PublishWorkers(Clock::time_point now) {
  constexpr std::chrono::seconds kWorkersPublishPeriod{1};
  const double seconds = SecondsBetween(workers_published_, now);
  if (now - workers_published_ < kWorkersPublishPeriod) return;
  workers_published_ = now;
  std::vector<WorkerActivity> table;
  for (auto& [id, worker] : workers_) {
    const int64_t steps = worker.env_steps - worker.env_steps_published;
    worker.env_steps_published = worker.env_steps;
    table.push_back(WorkerActivity{id, worker.seed, worker.pushes, worker.rejected,
                                   worker.env_steps, static_cast<double>(steps) / seconds,
                                   worker.last_heard});
  }
  std::lock_guard<std::mutex> lock(workers_mutex_);
  published_workers_ = std::move(table);
}

std::vector<WorkerActivity> LearnerService::workers() const {
  std::lock_guard<std::mutex> lock(workers_mutex_);
  return published_workers_;
}

LearnerStats LearnerService::stats() const {
  const TrainingCounters counters = server_->counters();
  std::lock_guard<std::mutex> lock(stats_mutex_);
  LearnerStats stats = stats_;
  stats.version = server_->version();
  stats.env_steps = counters.env_steps;
  stats.episodes = counters.episodes;
  stats.updates = counters.updates;
  stats.rejected_stale = counters.rejected_stale;
  stats.rejected_invalid = counters.rejected_invalid + invalid_;
  stats.malformed_frames = malformed_;
  if (started_) {
    const double live = SecondsBetween(*started_, stopped_.value_or(Clock::now()));
    stats.seconds = seconds_before_resume_ + live;
    stats.steps_per_second = live > 0 ? static_cast<double>(counters.env_steps) / live : 0.0;
  }
  return stats;
}

void LearnerService::FillStats(wire::StatsReply* reply) const {
  const LearnerStats s = stats();
  reply->set_version(static_cast<uint64_t>(s.version));
  reply->set_workers_alive(s.workers_alive);
  reply->set_env_steps(s.env_steps);
  reply->set_episodes(s.episodes);
  reply->set_updates(s.updates);
  reply->set_rejected_stale(s.rejected_stale);
  reply->set_rejected_invalid(s.rejected_invalid);
  reply->set_malformed_frames(s.malformed_frames);
  reply->set_seconds(s.seconds);
  reply->set_steps_per_second(s.steps_per_second);
  reply->set_sampled_return(s.sampled_return);
  reply->set_score(s.score.score);
  reply->set_optimal_score(s.score.optimal_score);
  reply->set_gap(s.score.gap);
  reply->set_solved(s.score.solved);
  reply->set_finished(s.finished);
  reply->set_algorithm(std::string(AlgorithmName(options_.algorithm)));
  reply->set_game(std::string(GameName(options_.game.game)));
  reply->set_evaluations(s.evaluations);
  reply->set_workers_seen(s.workers_seen);
}

void WriteLearnerReport(const TrainOptions& options, const LearnerOptions& learner,
                        const LearnerStats& stats, ReportFormat format, std::ostream& out) {
  const int workers = learner.launched_workers > 0 ? learner.launched_workers
                                                   : static_cast<int>(stats.workers_seen);
  if (format == ReportFormat::kJson) {
    out << "{\"algorithm\":" << JsonString(std::string(AlgorithmName(options.algorithm)))
        << ",\"game\":" << JsonString(std::string(GameName(options.game.game)))
        << ",\"gamma\":" << JsonNumber(options.gamma) << ",\"seed\":" << options.seed
        << ",\"env_steps\":" << stats.env_steps << ",\"updates\":" << stats.updates
        << ",\"seconds\":" << JsonNumber(stats.seconds)
        << ",\"score\":" << JsonNumber(stats.score.score)
        << ",\"optimal_score\":" << JsonNumber(stats.score.optimal_score)
        << ",\"gap\":" << JsonNumber(stats.score.gap)
        << ",\"optimal_action_share\":" << JsonNumber(stats.score.optimal_action_share)
        << ",\"solved\":" << (stats.score.solved ? "true" : "false") << ",\"workers\":" << workers
        << ",\"steps_per_second\":" << JsonNumber(stats.steps_per_second)
        << ",\"rejected_stale\":" << stats.rejected_stale
        << ",\"rejected_invalid\":" << stats.rejected_invalid
        << ",\"malformed_frames\":" << stats.malformed_frames << ",\"version\":" << stats.version
        << ",\"stop_reason\":" << JsonString(stats.stop_reason) << ",\"checkpoint\":"
        << (options.checkpoint.empty() ? "null" : JsonString(options.checkpoint)) << "}\n";
    return;
  }
  out << std::fixed;
  out << "taxi train: " << AlgorithmName(options.algorithm) << " on " << options.game.Describe()
      << ", " << workers << " worker(s)\n"
      << "  stopped:        " << stats.stop_reason << "\n"
      << "  solved:         " << (stats.score.solved ? "yes" : "no") << " (gap < "
      << std::setprecision(2) << kSolvedGap << ")\n"
      << std::setprecision(3) << "  score:          " << stats.score.score << " (optimal "
      << stats.score.optimal_score << ", gap " << stats.score.gap << ")\n"
      << "  optimal action: " << std::setprecision(1) << 100.0 * stats.score.optimal_action_share
      << "% of reachable states\n"
      << "  env steps:      " << stats.env_steps << " in " << std::setprecision(2) << stats.seconds
      << " s (" << std::setprecision(0) << stats.steps_per_second << " steps/s)\n"
      << "  updates:        " << stats.updates << " (version " << stats.version << ")\n"
      << "  rejected:       " << stats.rejected_stale << " stale, " << stats.rejected_invalid
      << " invalid; " << stats.malformed_frames << " malformed frames\n"
      << "  gamma " << std::setprecision(2) << options.gamma << ", seed " << options.seed << "\n";
  if (!options.checkpoint.empty()) out << "  checkpoint:     " << options.checkpoint << "\n";
  out.unsetf(std::ios::floatfield);
}

std::string PolicyGrid(const TrainOptions& options, const Eigen::VectorXf& weights) {
  const NetworkShape shape = options.network_shape();
  ActorCriticNet net(shape, 1);
  net.SetParameters(std::span<const float>(weights.data(), weights.size()));
  const NetworkPolicies policies = ComputePolicies(&net, options.masking);
  constexpr int kFrom = 0, kTo = 3;  // R to B: the longest trip on the map
  std::string out =
      "greedy policy (v ^ > < move, P pickup, D dropoff), passenger R -> B:\n"
      "  waiting at R      aboard\n";
  for (int line = 0; line < static_cast<int>(kMap.size()); ++line) {
    out += "  ";
    for (int passenger : {kFrom, kInTaxi}) {
      std::string row(kMap[line]);
      if (line >= 1 && line <= kGridSize) {
        for (int col = 0; col < kGridSize; ++col) {
          TaxiState state{line - 1, col, passenger, kTo, 0};
          row[1 + 2 * col] = ActionSymbol(policies.greedy[EncodeState(state)]);
        }
      }
      out += row + "       ";
    }
    out += "\n";
  }
  return out;
}

std::string ProgressLine(const wire::StatsReply& stats) {
  char line[256];
  std::snprintf(line, sizeof(line),
                "version %" PRIu64 " | %" PRId64
                " steps | %.0f steps/s | %d workers | "
                "return %.1f | score %.2f | gap %.3f",
                stats.version(), stats.env_steps(), stats.steps_per_second(), stats.workers_alive(),
                stats.sampled_return(), stats.score(), stats.gap());
  return line;
}

}  // namespace taxirl
