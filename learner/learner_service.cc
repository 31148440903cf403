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
  app->add_option("--run-dir", options->run_dir,
                  "Folder of the run: config, checkpoint, metrics.jsonl, report.json "
                  "(default: runs/<algorithm>-<game>-seed<S>-<UTC time>)");
  app->add_flag("--resume", options->resume, "Continue the run from its checkpoint if it has one");
  app->add_option("--metrics", options->metrics,
                  "File for one JSON line per exact check (default: metrics.jsonl of the run)");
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
                               std::unique_ptr<ServerTransport> transport,
                               std::unique_ptr<Trainer> trainer)
    : options_(options),
      learner_(learner),
      transport_(std::move(transport)),
      trainer_(std::move(trainer)),
      server_(&trainer_->server()),
      shape_(options.network_shape()) {}

LearnerService::~LearnerService() = default;

Result<std::unique_ptr<LearnerService>> LearnerService::Create(
    const TrainOptions& options, const LearnerOptions& learner,
    std::unique_ptr<ServerTransport> transport, const std::string& config_text) {
  if (Status status = options.Validate(); !status.ok()) return status;
  if (Status status = learner.Validate(); !status.ok()) return status;
  TrainerOptions trainer_options{
      .run_dir = learner.run_dir,
      .resume = learner.resume ? ResumeMode::kContinue : ResumeMode::kFresh,
      .config_text = config_text,
      .metrics = learner.metrics,
      .checkpoint_interval_seconds = learner.checkpoint_interval_seconds,
      .progress_seconds = learner.progress_seconds,
      .description = {.program = "taxi-learner",
                      .mode = "distributed",
                      .launched_workers = learner.launched_workers}};
  auto trainer = Trainer::Create(options, trainer_options);
  if (!trainer.ok()) return trainer.status();
  std::unique_ptr<LearnerService> service(
      new LearnerService(options, learner, std::move(transport), std::move(*trainer)));
  spdlog::info(fmt::runtime("learner: {} on {} ({}), listening on {}"),
               AlgorithmName(options.algorithm), GameName(options.game.game),
               service->shape_.Describe(), service->transport_->endpoint());
  return service;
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
  return !trainer_->stop_reason().empty();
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
  const bool finished = trainer_->finished();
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
  trainer_->Start();
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++workers_seen_;
    workers_alive_ = static_cast<int>(workers_.size());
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
  if (FindWorker(push.worker_id(), peer) == nullptr) {
    return CountMalformed(peer, wire::Error::ERROR_NOT_REGISTERED,
                          "gradient from unregistered worker '" + push.worker_id() + "'");
  }
  Status status = CheckCounters(push.counters());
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

  const ApplyResult result =
      trainer_->Apply(update_, static_cast<int64_t>(push.version()), push.worker_id());
  SendAck(peer, ToVerdict(result.verdict), result.reason, push.want_weights());
}

void LearnerService::HandleA2cGradient(const PeerId& peer, const wire::GradientPush& push) {
  const int64_t version = server_->version();
  const int64_t age = version - static_cast<int64_t>(push.version());
  if (age > options_.max_staleness || age < 0) {
    // Hand it to the server anyway, so that the rejection is counted where all are.
    const ApplyResult result =
        trainer_->Apply(update_, static_cast<int64_t>(push.version()), push.worker_id());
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
  const ApplyResult result = trainer_->Apply(a2c_batch_, a2c_oldest_version_, "");
  auto pending = std::move(a2c_pending_);
  a2c_pending_.clear();
  for (const auto& [id, gradient] : pending) {
    SendAck(gradient.peer, ToVerdict(result.verdict), result.reason, gradient.want_weights);
  }
}

void LearnerService::SendAck(const PeerId& peer, wire::Ack::Verdict verdict,
                             const std::string& reason, bool want_weights) {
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
  out_.mutable_stop()->set_reason(trainer_->stop_reason());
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
      workers_alive_ = static_cast<int>(workers_.size());
    }
    if (options_.algorithm == Algorithm::kA2c) MaybeStepA2c();
  }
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

  if (trainer_->finished()) return;
  trainer_->SetPeers(Peers());
  trainer_->Periodic();
}

PeerCounters LearnerService::Peers() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return {.workers_alive = workers_alive_,
          .workers_seen = workers_seen_,
          .rejected_undecodable = invalid_,
          .malformed_frames = malformed_};
}

Status LearnerService::Finish(const std::string& reason) {
  if (trainer_->finished()) return Status::Ok();
  trainer_->SetPeers(Peers());
  trainer_->Stop(reason);
  spdlog::info(fmt::runtime("learner: stopping ({}), telling {} workers"), trainer_->stop_reason(),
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
  trainer_->SetPeers(Peers());
  // A checkpoint that cannot be written is reported in stats().checkpoint_error.
  if (trainer_->Finish().ok() && !trainer_->checkpoint_path().empty()) {
    spdlog::info(fmt::runtime("learner: checkpoint written to {}"), trainer_->checkpoint_path());
  }
  return Status::Ok();
}

LearnerStats LearnerService::stats() const {
  trainer_->SetPeers(Peers());
  return trainer_->stats();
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
  reply->set_sampled_return(s.sampled_return.value_or(NAN));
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

TrainingStats StatsFromWire(const wire::StatsReply& reply) {
  TrainingStats stats;
  stats.version = static_cast<int64_t>(reply.version());
  stats.workers_alive = reply.workers_alive();
  stats.workers_seen = reply.workers_seen();
  stats.env_steps = reply.env_steps();
  stats.episodes = reply.episodes();
  stats.updates = reply.updates();
  stats.rejected_stale = reply.rejected_stale();
  stats.rejected_invalid = reply.rejected_invalid();
  stats.malformed_frames = reply.malformed_frames();
  stats.seconds = reply.seconds();
  stats.steps_per_second = reply.steps_per_second();
  if (std::isfinite(reply.sampled_return())) stats.sampled_return = reply.sampled_return();
  stats.score.score = reply.score();
  stats.score.optimal_score = reply.optimal_score();
  stats.score.gap = reply.gap();
  stats.score.solved = reply.solved();
  stats.finished = reply.finished();
  stats.evaluations = reply.evaluations();
  return stats;
}

std::string ProgressLine(const wire::StatsReply& stats) {
  return ProgressLine(StatsFromWire(stats));
}

}  // namespace taxirl
