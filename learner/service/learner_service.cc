#include "learner/service/learner_service.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/wire/experience_codec.h"
#include "common/wire/wire_codec.h"
#include "learner/service/stats_wire.h"

namespace taxirl {
namespace {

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

// The worker id a frame names; empty for messages without one.
const std::string& ClaimedWorkerId(const wire::Envelope& envelope) {
  static const std::string kNone;
  switch (envelope.body_case()) {
    case wire::Envelope::kRegister:
      return envelope.register_().worker_id();
    case wire::Envelope::kWeightsRequest:
      return envelope.weights_request().worker_id();
    case wire::Envelope::kGradientPush:
      return envelope.gradient_push().worker_id();
    case wire::Envelope::kExperiencePush:
      return envelope.experience_push().worker_id();
    case wire::Envelope::kHeartbeat:
      return envelope.heartbeat().worker_id();
    default:
      return kNone;
  }
}

// The losses a push reports, for the metrics: a value outside what a rule can report (a
// policy loss not finite, a negative value loss, an entropy outside [0, log 6]) is NaN,
// as a loss the push does not report is; the update itself never depends on them.
void ReportedLosses(const wire::RolloutCounters& counters, RolloutGradient* update) {
  constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
  constexpr double kMaxLoss = 1e12;
  const double policy = counters.has_policy_loss() ? counters.policy_loss() : kNone;
  const double value = counters.has_value_loss() ? counters.value_loss() : kNone;
  const double entropy = counters.has_entropy() ? counters.entropy() : kNone;
  update->policy_loss = std::abs(policy) <= kMaxLoss ? policy : kNone;
  update->value_loss = value >= 0.0 && value <= kMaxLoss ? value : kNone;
  update->entropy = entropy >= 0.0 && entropy <= std::log(static_cast<double>(kNumActions)) + 1e-6
                        ? entropy
                        : kNone;
}

// A push of either kind: a GradientPush or an ExperiencePush.
template <typename Push>
PushAnswer AnswerTo(const Push& push) {
  return PushAnswer{.worker_id = push.worker_id(),
                    .want_weights = push.want_weights(),
                    .held_version = static_cast<int64_t>(push.held_version())};
}

}  // namespace

LearnerService::LearnerService(const TrainOptions& options, const LearnerOptions& learner,
                               std::unique_ptr<ServerTransport> transport,
                               std::unique_ptr<Trainer> trainer)
    : options_(options),
      learner_(learner),
      clock_(learner.clock),
      transport_(std::move(transport)),
      trainer_(std::move(trainer)),
      server_(&trainer_->server()),
      shape_(options.network_shape()),
      registry_(learner.max_workers),
      admission_(PushLimits::For(options, options.rollouts_summed_per_push()), GradientRule{},
                 options.network_shape()),
      a2c_(learner.a2c_step_deadline) {
  batch_.reserve(kMaxBatch);
  answers_.reserve(kMaxBatch);
}

LearnerService::~LearnerService() = default;

Result<std::unique_ptr<LearnerService>> LearnerService::Create(
    const TrainOptions& options, const LearnerOptions& learner,
    std::unique_ptr<ServerTransport> transport, const std::string& config_text,
    ConfigFile config_file) {
  if (Status status = options.Validate(); !status.ok()) return status;
  if (Status status = learner.Validate(); !status.ok()) return status;
  TrainerOptions trainer_options{
      .run_dir = learner.run_dir,
      .resume = learner.resume ? ResumeMode::kContinue : ResumeMode::kFresh,
      .config_text = config_text,
      .config_file = config_file,
      .metrics = learner.metrics,
      .checkpoint_interval_seconds = learner.checkpoint_interval_seconds,
      .progress_seconds = learner.progress_seconds,
      .max_check_share = learner.max_check_share,
      .checks_on_own_thread = true,
      .description = {.program = "taxi-learner",
                      .mode = "distributed",
                      .launched_workers = learner.launched_workers},
      .cannot_learn_seconds = learner.cannot_learn_seconds,
      .clock = learner.clock};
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
  if (received->has_value()) {
    batch_.push_back(std::move(**received));
    // What is already queued behind it joins the batch: one pass, one answer each.
    while (static_cast<int>(batch_.size()) < kMaxBatch) {
      auto more = transport_->Receive(std::chrono::milliseconds(0));
      if (!more.ok()) return more.status();
      if (!more->has_value()) break;
      batch_.push_back(std::move(**more));
    }
    for (const ServerMessage& message : batch_) Handle(message);
    batch_.clear();
    AnswerPushes();
  }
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
  if (!registry_.KeyMayUse(ClaimedWorkerId(in_), message.peer_key)) {
    return CountMalformed(
        peer, wire::Error::ERROR_ID_TAKEN,
        "worker id '" + ClaimedWorkerId(in_) + "' is registered by another client key");
  }
  const Clock::TimePoint now = clock_->Now();
  switch (in_.body_case()) {
    case wire::Envelope::kRegister:
      if (finished_) return SendStop(peer);
      return HandleRegister(message, in_.register_());
    case wire::Envelope::kWeightsRequest: {
      WorkerRegistry::Worker* worker =
          registry_.Heard(in_.weights_request().worker_id(), peer, now);
      if (worker == nullptr) {
        return CountMalformed(
            peer, wire::Error::ERROR_NOT_REGISTERED,
            "weights requested by unregistered worker '" + in_.weights_request().worker_id() + "'");
      }
      if (finished_) return SendStop(peer);
      if (Status status = transport_->SendShared(peer, WeightsFrame()); !status.ok()) {
        spdlog::warn(fmt::runtime("learner: {}"), status.message());
      }
      worker->last_sent = now;
      return;
    }
    case wire::Envelope::kGradientPush:
      if (finished_ && registry_.Heard(in_.gradient_push().worker_id(), peer, now) != nullptr) {
        return SendStop(peer);
      }
      return HandleGradient(peer, in_.gradient_push());
    case wire::Envelope::kExperiencePush:
      if (finished_ && registry_.Heard(in_.experience_push().worker_id(), peer, now) != nullptr) {
        return SendStop(peer);
      }
      return HandleExperience(peer, in_.experience_push());
    case wire::Envelope::kHeartbeat:
      if (registry_.Heard(in_.heartbeat().worker_id(), peer, now) == nullptr) {
        return CountMalformed(
            peer, wire::Error::ERROR_NOT_REGISTERED,
            "heartbeat from unregistered worker '" + in_.heartbeat().worker_id() + "'");
      }
      if (finished_) return SendStop(peer);
      return;  // Heard() refreshed its liveness; no answer needed
    case wire::Envelope::kStatsRequest:
      // What the reply says is what stats() says from now on.
      PublishPeers();
      out_.Clear();
      StatsToWire(options_, stats(), out_.mutable_stats_reply());
      return Reply(peer, &out_);
    default:
      return CountMalformed(peer, wire::Error::ERROR_UNEXPECTED,
                            "the learner does not accept message " +
                                std::to_string(static_cast<int>(in_.body_case())));
  }
}

void LearnerService::HandleRegister(const ServerMessage& message, const wire::Register& request) {
  const PeerId& peer = message.peer;
  if (request.worker_id().empty()) {
    return CountMalformed(peer, wire::Error::ERROR_MALFORMED,
                          "register: wanted a worker id, got an empty one");
  }
  if (request.has_expected_shape()) {
    auto shape = ShapeFromProto(request.expected_shape(), options_.game.game);
    if (!shape.ok() || !(*shape == shape_)) {
      return CountMalformed(peer, wire::Error::ERROR_INCOMPATIBLE,
                            "worker '" + request.worker_id() +
                                "' expects another network; the learner runs " + shape_.Describe());
    }
  }
  const Clock::TimePoint now = clock_->Now();
  // With CURVE the id is now this key's: no other key may use it.
  const WorkerRegistry::Registration registration =
      registry_.Register(request.worker_id(), peer, message.peer_key, request.seed(), now);
  if (registration.admission == WorkerRegistry::Admission::kRefused) {
    ++peers_.registrations_refused;
    return SendFrame(peer, EncodeError(wire::Error::ERROR_BUSY, registration.refusal));
  }
  // The same connection registering again starts its a2c step afresh.
  if (registration.admission == WorkerRegistry::Admission::kAgain) a2c_.Forget(request.worker_id());
  ++peers_.workers_seen;
  peers_.workers_alive = registry_.size();
  cost_.Start(now);
  trainer_->Start();

  out_.Clear();
  wire::RegisterReply* reply = out_.mutable_register_reply();
  GameToProto(options_.game, reply->mutable_game());
  ShapeToProto(shape_, reply->mutable_shape());
  TrainOptionsToWire(options_, reply->mutable_train_options());
  reply->set_heartbeat_interval_ms(static_cast<int32_t>(learner_.heartbeat_interval.count()));
  reply->set_heartbeat_liveness(learner_.heartbeat_liveness);
  reply->set_max_staleness(static_cast<uint32_t>(options_.max_staleness));
  Reply(peer, &out_);
}

WorkerRegistry::Worker* LearnerService::PushSender(const PeerId& peer, const std::string& worker_id,
                                                   std::string_view kind, Clock::TimePoint now) {
  WorkerRegistry::Worker* worker = registry_.Heard(worker_id, peer, now);
  if (worker == nullptr) {
    CountMalformed(peer, wire::Error::ERROR_NOT_REGISTERED,
                   std::string(kind) + " from unregistered worker '" + worker_id + "'");
    return nullptr;
  }
  ++worker->pushes;
  ++peers_.pushes;
  return worker;
}

void LearnerService::HandleGradient(const PeerId& peer, const wire::GradientPush& push) {
  const Clock::TimePoint now = clock_->Now();
  WorkerRegistry::Worker* worker = PushSender(peer, push.worker_id(), "gradient", now);
  if (worker == nullptr) return;
  PushAnswer answer = AnswerTo(push);
  // Nothing of the push is used before both checks said yes (learner/service/push_admission.h).
  const wire::RolloutCounters& counters = push.counters();
  Status status = admission_.CheckCounters(counters.env_steps(), counters.episodes(),
                                           counters.sum_of_returns());
  if (status.ok()) status = DecodeGradient(shape_, push, &update_.gradient);
  double norm = 0.0;
  const std::span<const float> gradient(update_.gradient.data(), update_.gradient.size());
  if (status.ok()) status = admission_.CheckGradient(gradient, &norm);
  if (status.ok()) status = admission_.CheckPolicyHead(gradient, norm);
  if (!status.ok()) return RefusePush(std::move(answer), status, now);
  update_.env_steps = counters.env_steps();
  update_.episodes_finished = counters.episodes();
  update_.episode_return_sum = counters.sum_of_returns();
  ReportedLosses(counters, &update_);
  if (options_.algorithm == Algorithm::kA2c) return HandleA2cGradient(push, norm);

  // Applied now, in arrival order: the batch changes when answers go, not what is applied.
  const ApplyResult result =
      trainer_->Apply(update_, static_cast<int64_t>(push.version()), push.worker_id());
  if (result.accepted()) {
    admission_.Accepted(norm);
    worker->env_steps += update_.env_steps;
  }
  answer.verdict = ToVerdict(result.verdict);
  answer.reason = result.reason;
  answers_.push_back(std::move(answer));
}

void LearnerService::RefusePush(PushAnswer answer, const Status& why, Clock::TimePoint now) {
  ++peers_.rejected_invalid;
  if (int64_t suppressed = 0; refused_push_log_.Allow(now, &suppressed)) {
    spdlog::warn(fmt::runtime("learner: push from worker '{}' refused: {}{}"), answer.worker_id,
                 why.message(),
                 suppressed > 0 ? fmt::format(" ({} more refusals not logged)", suppressed) : "");
  }
  trainer_->Refused(why.message());
  answer.verdict = wire::Ack::VERDICT_INVALID;
  answer.reason = why.message();
  answers_.push_back(std::move(answer));
}

void LearnerService::HandleExperience(const PeerId& peer, const wire::ExperiencePush& push) {
  const Clock::TimePoint now = clock_->Now();
  WorkerRegistry::Worker* worker = PushSender(peer, push.worker_id(), "experience", now);
  if (worker == nullptr) return;
  PushAnswer answer = AnswerTo(push);
  // Nothing of the push is used before every check said yes.
  const wire::RolloutCounters& counters = push.counters();
  Status status = admission_.CheckCounters(counters.env_steps(), counters.episodes(),
                                           counters.sum_of_returns());
  if (status.ok() && static_cast<int64_t>(push.version()) > server_->version()) {
    status = Status::InvalidArgument(
        "experience acted with version " + std::to_string(push.version()) +
        ", which the learner has not made (it is at " + std::to_string(server_->version()) + ")");
  }
  if (status.ok()) status = DecodeExperience(push, options_, &experience_);
  if (!status.ok()) return RefusePush(std::move(answer), status, now);
  const ApplyResult result = trainer_->ApplyExperience(
      experience_, static_cast<int64_t>(push.version()), push.worker_id());
  if (result.accepted()) worker->env_steps += experience_.env_steps();
  answer.verdict = ToVerdict(result.verdict);
  answer.reason = result.reason;
  answers_.push_back(std::move(answer));
}

void LearnerService::HandleA2cGradient(const wire::GradientPush& push, double gradient_norm) {
  const int64_t version = static_cast<int64_t>(push.version());
  const int64_t age = server_->version() - version;
  PushAnswer answer = AnswerTo(push);
  answer.gradient_norm = gradient_norm;
  answer.env_steps = update_.env_steps;
  if (age > options_.max_staleness || age < 0) {
    // Hand it to the server anyway, so that the rejection is counted where all are.
    const ApplyResult result = trainer_->Apply(update_, version, push.worker_id());
    answer.verdict = ToVerdict(result.verdict);
    answer.reason = result.reason;
    answers_.push_back(std::move(answer));
    return;
  }
  if (a2c_.Has(push.worker_id())) {
    answer.verdict = wire::Ack::VERDICT_DUPLICATE;
    answer.reason = "one gradient per worker per a2c step; this step already has yours";
    answers_.push_back(std::move(answer));
    return;
  }
  a2c_.Add(update_, version, std::move(answer), clock_->Now());
  MaybeStepA2c();
}

void LearnerService::MaybeStepA2c() {
  const std::optional<A2cRound::Step> step =
      a2c_.TakeIfDue(registry_, clock_->Now(), &a2c_mean_, &a2c_answers_);
  if (!step) return;
  peers_.a2c_left_out += step->left_out;
  const ApplyResult result = trainer_->Apply(a2c_mean_, step->oldest_version, "");
  for (PushAnswer& answer : a2c_answers_) {
    if (result.accepted()) {
      admission_.Accepted(answer.gradient_norm);
      if (WorkerRegistry::Worker* worker = registry_.Find(answer.worker_id)) {
        worker->env_steps += answer.env_steps;
      }
    }
    answer.verdict = ToVerdict(result.verdict);
    answer.reason = result.reason;
    answers_.push_back(std::move(answer));
  }
  a2c_answers_.clear();
}

void LearnerService::AnswerPushes() {
  if (answers_.empty()) return;
  const int64_t version = server_->version();
  const Clock::TimePoint now = clock_->Now();
  for (const PushAnswer& answer : answers_) {
    WorkerRegistry::Worker* worker = registry_.Find(answer.worker_id);
    if (worker == nullptr) continue;  // forgotten meanwhile: nobody to answer
    worker->rejected += answer.verdict != wire::Ack::VERDICT_APPLIED;
    const bool weights =
        answer.want_weights && version - answer.held_version > options_.max_weights_lag;
    out_.Clear();
    wire::Ack* ack = out_.mutable_ack();
    ack->set_verdict(answer.verdict);
    ack->set_reason(answer.reason);
    ack->set_version(static_cast<uint64_t>(version));
    ack->set_weights_follow(weights);
    EncodeEnvelope(&out_, &frame_);
    // The weights go in the Ack's message: one wake-up for the worker, no copy here.
    SendFrame(worker->peer, frame_, weights ? SendMore::kYes : SendMore::kNo);
    if (weights) {
      if (Status status = transport_->SendShared(worker->peer, WeightsFrame()); !status.ok()) {
        spdlog::warn(fmt::runtime("learner: {}"), status.message());
      }
    }
    worker->last_sent = now;
  }
  answers_.clear();
}

const std::shared_ptr<const std::string>& LearnerService::WeightsFrame() {
  if (weights_frame_version_ != server_->version() || !weights_frame_) {
    weights_frame_version_ = server_->CopyWeights(&weights_);
    weights_frame_ = EncodeWeightsFrame(weights_, static_cast<uint64_t>(weights_frame_version_));
  }
  return weights_frame_;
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

void LearnerService::SendFrame(const PeerId& peer, std::string_view frame, SendMore more) {
  if (Status status = transport_->Send(peer, frame, more); !status.ok()) {
    spdlog::warn(fmt::runtime("learner: {}"), status.message());
  }
}

void LearnerService::CountMalformed(const PeerId& peer, wire::Error::Code code,
                                    const std::string& why) {
  const int64_t count = ++peers_.malformed_frames;
  // Log the first and then every power of two: a flood of garbage cannot flood the log.
  if ((count & (count - 1)) == 0) {
    spdlog::warn(fmt::runtime("learner: bad frame #{}: {}"), count, why);
  }
  if (!peer.empty()) SendFrame(peer, EncodeError(code, why));
}

void LearnerService::Periodic() {
  const Clock::TimePoint now = clock_->Now();
  // Heartbeats first: a worker is never forgotten before it was sent one, however late
  // this thread got to run.
  registry_.SendHeartbeats(now, learner_.heartbeat_interval,
                           [this](const std::string& id, const PeerId& peer) {
                             out_.Clear();
                             out_.mutable_heartbeat()->set_worker_id(id);
                             Reply(peer, &out_);
                           });
  for (const std::string& id :
       registry_.ForgetSilent(now, learner_.heartbeat_interval * learner_.heartbeat_liveness)) {
    a2c_.Forget(id);
  }
  peers_.workers_alive = registry_.size();
  // A forgotten worker, or the deadline, may complete the step.
  if (options_.algorithm == Algorithm::kA2c) {
    MaybeStepA2c();
    AnswerPushes();
  }
  registry_.PublishActivity(now);
  PublishPeers();
  if (finished_) return;
  trainer_->Periodic();
}

void LearnerService::PublishPeers() {
  peers_.rejected_outlier = admission_.outliers();
  peers_.rejected_implausible = admission_.implausible();
  peers_.refused_handshakes = transport_->denied_handshakes();
  trainer_->SetPeers(peers_);
}

Status LearnerService::Finish(const std::string& reason) {
  if (finished_) return Status::Ok();
  PublishPeers();
  trainer_->Stop(reason);
  finished_ = true;
  cost_.Log(stats(), clock_->Now());
  spdlog::info(fmt::runtime("learner: stopping ({}), telling {} workers"), trainer_->stop_reason(),
               registry_.size());
  for (const auto& [id, worker] : registry_.workers()) SendStop(worker.peer);
  a2c_.DropAnswers();
  // Late frames are answered for the drain time, or until no connection is left: the
  // workers told have gone, and nobody else can still ask.
  constexpr std::chrono::milliseconds kDrainSlice{5};
  const Clock::TimePoint drain_end = clock_->Now() + learner_.drain;
  for (Clock::TimePoint now = clock_->Now(); now < drain_end && transport_->open_connections() != 0;
       now = clock_->Now()) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(drain_end - now);
    auto received = transport_->Receive(std::min(left, kDrainSlice));
    if (!received.ok()) return received.status();
    if (received->has_value()) Handle(**received);
  }
  PublishPeers();
  // A checkpoint that cannot be written is reported in stats().checkpoint_error.
  if (trainer_->Finish().ok() && !trainer_->checkpoint_path().empty()) {
    spdlog::info(fmt::runtime("learner: checkpoint written to {}"), trainer_->checkpoint_path());
  }
  return Status::Ok();
}

}  // namespace taxirl
