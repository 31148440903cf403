#include "learner/service/learner_service.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <sstream>

#include "common/files/checkpoint.h"
#include "common/wire/experience_codec.h"
#include "common/wire/wire_codec.h"
#include "learner/training/training_report.h"

namespace taxirl {
namespace {

using Clock = std::chrono::steady_clock;

// User and system CPU of this process, every thread (ZeroMQ's I/O thread included).
double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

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

// The worker id a frame names; empty for messages without one.
std::string ClaimedWorkerId(const wire::Envelope& envelope) {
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
      return {};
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

}  // namespace

LearnerService::LearnerService(const TrainOptions& options, const LearnerOptions& learner,
                               std::unique_ptr<ServerTransport> transport,
                               std::unique_ptr<Trainer> trainer)
    : options_(options),
      learner_(learner),
      transport_(std::move(transport)),
      trainer_(std::move(trainer)),
      server_(&trainer_->server()),
      shape_(options.network_shape()),
      admission_(PushLimits::For(options, options.rollouts_summed_per_push()), GradientRule{},
                 options.network_shape()),
      registrations_(kRegistrationsPerSecond, kRegistrationBurst),
      a2c_step_(learner.a2c_step_deadline) {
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
      .cannot_learn_seconds = learner.cannot_learn_seconds};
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
  if (!KeyMayUse(in_, message.peer_key)) {
    return CountMalformed(
        peer, wire::Error::ERROR_ID_TAKEN,
        "worker id '" + ClaimedWorkerId(in_) + "' is registered by another client key");
  }
  switch (in_.body_case()) {
    case wire::Envelope::kRegister: {
      if (finished_) return SendStop(peer);
      HandleRegister(peer, in_.register_());
      // With CURVE the id is now this key's: no other key may use it.
      auto it = workers_.find(in_.register_().worker_id());
      if (it != workers_.end() && it->second.peer == peer) it->second.key = message.peer_key;
      return;
    }
    case wire::Envelope::kWeightsRequest: {
      Worker* worker = FindWorker(in_.weights_request().worker_id(), peer);
      if (worker == nullptr) {
        return CountMalformed(
            peer, wire::Error::ERROR_NOT_REGISTERED,
            "weights requested by unregistered worker '" + in_.weights_request().worker_id() + "'");
      }
      if (finished_) return SendStop(peer);
      if (Status status = transport_->SendShared(peer, WeightsFrame()); !status.ok()) {
        spdlog::warn(fmt::runtime("learner: {}"), status.message());
      }
      worker->last_sent = Clock::now();
      return;
    }
    case wire::Envelope::kGradientPush:
      if (finished_) {
        if (FindWorker(in_.gradient_push().worker_id(), peer) != nullptr) return SendStop(peer);
      }
      return HandleGradient(peer, in_.gradient_push());
    case wire::Envelope::kExperiencePush:
      if (finished_) {
        if (FindWorker(in_.experience_push().worker_id(), peer) != nullptr) return SendStop(peer);
      }
      return HandleExperience(peer, in_.experience_push());
    case wire::Envelope::kHeartbeat: {
      if (FindWorker(in_.heartbeat().worker_id(), peer) == nullptr) {
        return CountMalformed(
            peer, wire::Error::ERROR_NOT_REGISTERED,
            "heartbeat from unregistered worker '" + in_.heartbeat().worker_id() + "'");
      }
      if (finished_) return SendStop(peer);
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
  if (request.has_expected_shape()) {
    auto shape = ShapeFromProto(request.expected_shape(), options_.game.game);
    if (!shape.ok() || !(*shape == shape_)) {
      return CountMalformed(peer, wire::Error::ERROR_INCOMPATIBLE,
                            "worker '" + request.worker_id() +
                                "' expects another network; the learner runs " + shape_.Describe());
    }
  }
  const auto now = Clock::now();
  auto existing = workers_.find(request.worker_id());
  const bool known = existing != workers_.end();
  if (known && existing->second.peer != peer) {
    // Without CURVE a worker id is all a peer shows; the one alive keeps it until it is
    // forgotten, so that a peer re-registering another's id cannot make it lose pushes.
    return RefuseRegister(peer, "worker id '" + request.worker_id() +
                                    "' is in use by a live connection; it is free once that "
                                    "worker has been silent for the liveness time");
  }
  if (!known && static_cast<int>(workers_.size()) >= learner_.max_workers) {
    return RefuseRegister(peer, "the learner has the most workers it takes (--max-workers " +
                                    std::to_string(learner_.max_workers) + ")");
  }
  if (!known && !registrations_.TryTake(now)) {
    return RefuseRegister(peer, "too many registrations at once (at most " +
                                    std::to_string(static_cast<int>(kRegistrationsPerSecond)) +
                                    " new workers a second); try again later");
  }
  // The same connection registering again starts its a2c step afresh.
  if (known) {
    a2c_step_.Forget(request.worker_id());
    a2c_answers_.erase(request.worker_id());
  }
  workers_[request.worker_id()] = Worker{peer, now, now, request.seed()};
  if (!first_registered_) {
    first_registered_ = now;
    cpu_seconds_at_start_ = ProcessCpuSeconds();
  }
  trainer_->Start();
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++workers_seen_;
    workers_alive_ = static_cast<int>(workers_.size());
  }
  if (int64_t suppressed = 0; register_log_.Allow(now, &suppressed)) {
    spdlog::info(fmt::runtime("learner: worker '{}' {} (seed {}), {} alive{}"), request.worker_id(),
                 known ? "registered again" : "registered", request.seed(), workers_.size(),
                 suppressed > 0 ? fmt::format(" ({} registrations not logged)", suppressed) : "");
  }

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

void LearnerService::HandleGradient(const PeerId& peer, const wire::GradientPush& push) {
  Worker* worker = FindWorker(push.worker_id(), peer);
  if (worker == nullptr) {
    return CountMalformed(peer, wire::Error::ERROR_NOT_REGISTERED,
                          "gradient from unregistered worker '" + push.worker_id() + "'");
  }
  ++worker->pushes;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++pushes_;
  }
  Answer answer{push.worker_id(),
                wire::Ack::VERDICT_APPLIED,
                {},
                push.want_weights(),
                static_cast<int64_t>(push.held_version())};
  // Nothing of the push is used before both checks said yes (learner/service/push_admission.h).
  const wire::RolloutCounters& counters = push.counters();
  Status status = admission_.CheckCounters(counters.env_steps(), counters.episodes(),
                                           counters.sum_of_returns());
  if (status.ok()) status = DecodeGradient(shape_, push, &update_.gradient);
  double norm = 0.0;
  const std::span<const float> gradient(update_.gradient.data(), update_.gradient.size());
  if (status.ok()) status = admission_.CheckGradient(gradient, &norm);
  if (status.ok()) status = admission_.CheckPolicyHead(gradient, norm);
  if (!status.ok()) {
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      ++invalid_;
      outliers_ = admission_.outliers();
      implausible_ = admission_.implausible();
    }
    if (int64_t suppressed = 0; refused_push_log_.Allow(Clock::now(), &suppressed)) {
      spdlog::warn(fmt::runtime("learner: push from worker '{}' refused: {}{}"), push.worker_id(),
                   status.message(),
                   suppressed > 0 ? fmt::format(" ({} more refusals not logged)", suppressed) : "");
    }
    trainer_->Refused(status.message());
    answer.verdict = wire::Ack::VERDICT_INVALID;
    answer.reason = status.message();
    answers_.push_back(std::move(answer));
    return;
  }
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

void LearnerService::HandleExperience(const PeerId& peer, const wire::ExperiencePush& push) {
  Worker* worker = FindWorker(push.worker_id(), peer);
  if (worker == nullptr) {
    return CountMalformed(peer, wire::Error::ERROR_NOT_REGISTERED,
                          "experience from unregistered worker '" + push.worker_id() + "'");
  }
  ++worker->pushes;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++pushes_;
  }
  Answer answer{push.worker_id(),
                wire::Ack::VERDICT_APPLIED,
                {},
                push.want_weights(),
                static_cast<int64_t>(push.held_version())};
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
  if (!status.ok()) {
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      ++invalid_;
    }
    if (int64_t suppressed = 0; refused_push_log_.Allow(Clock::now(), &suppressed)) {
      spdlog::warn(fmt::runtime("learner: experience from worker '{}' refused: {}{}"),
                   push.worker_id(), status.message(),
                   suppressed > 0 ? fmt::format(" ({} more refusals not logged)", suppressed) : "");
    }
    trainer_->Refused(status.message());
    answer.verdict = wire::Ack::VERDICT_INVALID;
    answer.reason = status.message();
    answers_.push_back(std::move(answer));
    return;
  }
  const ApplyResult result = trainer_->ApplyExperience(
      experience_, static_cast<int64_t>(push.version()), push.worker_id());
  if (result.accepted()) worker->env_steps += experience_.env_steps();
  answer.verdict = ToVerdict(result.verdict);
  answer.reason = result.reason;
  answers_.push_back(std::move(answer));
}

void LearnerService::RefuseRegister(const PeerId& peer, const std::string& why) {
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++registrations_refused_;
  }
  if (int64_t suppressed = 0; refuse_log_.Allow(Clock::now(), &suppressed)) {
    spdlog::warn(fmt::runtime("learner: registration refused: {}{}"), why,
                 suppressed > 0 ? fmt::format(" ({} more refusals not logged)", suppressed) : "");
  }
  SendFrame(peer, EncodeError(wire::Error::ERROR_BUSY, why));
}

void LearnerService::HandleA2cGradient(const wire::GradientPush& push, double gradient_norm) {
  const int64_t version = server_->version();
  const int64_t age = version - static_cast<int64_t>(push.version());
  Answer answer{push.worker_id(),
                wire::Ack::VERDICT_APPLIED,
                {},
                push.want_weights(),
                static_cast<int64_t>(push.held_version()),
                gradient_norm,
                update_.env_steps};
  if (age > options_.max_staleness || age < 0) {
    // Hand it to the server anyway, so that the rejection is counted where all are.
    const ApplyResult result =
        trainer_->Apply(update_, static_cast<int64_t>(push.version()), push.worker_id());
    answer.verdict = ToVerdict(result.verdict);
    answer.reason = result.reason;
    answers_.push_back(std::move(answer));
    return;
  }
  if (a2c_step_.Has(push.worker_id())) {
    answer.verdict = wire::Ack::VERDICT_DUPLICATE;
    answer.reason = "one gradient per worker per a2c step; this step already has yours";
    answers_.push_back(std::move(answer));
    return;
  }
  a2c_step_.Add(push.worker_id(), update_, static_cast<int64_t>(push.version()), Clock::now());
  if (auto worker = workers_.find(push.worker_id()); worker != workers_.end()) {
    worker->second.a2c_excused = false;
  }
  a2c_answers_[push.worker_id()] = std::move(answer);
  MaybeStepA2c();
}

void LearnerService::MaybeStepA2c() {
  if (a2c_step_.empty()) return;
  int missing = 0;
  for (const auto& [id, worker] : workers_) {
    missing += (a2c_step_.Has(id) || worker.a2c_excused) ? 0 : 1;
  }
  // The step waits for every live worker that has not been excused, up to its deadline.
  if (missing > 0 && !a2c_step_.DeadlinePassed(Clock::now())) return;
  if (missing > 0) {
    for (auto& [id, worker] : workers_) worker.a2c_excused |= !a2c_step_.Has(id);
    std::lock_guard<std::mutex> lock(stats_mutex_);
    a2c_left_out_ += missing;
  }
  const int64_t oldest = a2c_step_.Take(&a2c_mean_, &a2c_contributors_);
  const ApplyResult result = trainer_->Apply(a2c_mean_, oldest, "");
  for (const std::string& id : a2c_contributors_) {
    auto it = a2c_answers_.find(id);
    if (it == a2c_answers_.end()) continue;
    if (result.accepted()) {
      admission_.Accepted(it->second.gradient_norm);
      if (auto worker = workers_.find(id); worker != workers_.end()) {
        worker->second.env_steps += it->second.env_steps;
      }
    }
    it->second.verdict = ToVerdict(result.verdict);
    it->second.reason = result.reason;
    answers_.push_back(std::move(it->second));
    a2c_answers_.erase(it);
  }
}

void LearnerService::AnswerPushes() {
  if (answers_.empty()) return;
  const int64_t version = server_->version();
  const auto now = Clock::now();
  for (const Answer& answer : answers_) {
    auto worker = workers_.find(answer.worker_id);
    if (worker == workers_.end()) continue;  // forgotten meanwhile: nobody to answer
    worker->second.rejected += answer.verdict != wire::Ack::VERDICT_APPLIED;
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
    SendFrame(worker->second.peer, frame_, weights ? SendMore::kYes : SendMore::kNo);
    if (weights) {
      if (Status status = transport_->SendShared(worker->second.peer, WeightsFrame());
          !status.ok()) {
        spdlog::warn(fmt::runtime("learner: {}"), status.message());
      }
    }
    worker->second.last_sent = now;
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

bool LearnerService::KeyMayUse(const wire::Envelope& envelope, const std::string& peer_key) const {
  auto it = workers_.find(ClaimedWorkerId(envelope));
  return it == workers_.end() || it->second.key == peer_key;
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
  // Heartbeats first: a worker is never forgotten before it was sent one, however late
  // this thread got to run.
  for (auto& [id, worker] : workers_) {
    if (now - worker.last_sent >= learner_.heartbeat_interval) {
      out_.Clear();
      out_.mutable_heartbeat()->set_worker_id(id);
      EncodeEnvelope(&out_, &frame_);
      SendFrame(worker.peer, frame_);
      worker.last_sent = now;
    }
  }
  bool forgot = false;
  for (auto it = workers_.begin(); it != workers_.end();) {
    if (now - it->second.last_heard > silence) {
      if (int64_t suppressed = 0; forget_log_.Allow(now, &suppressed)) {
        spdlog::info(
            fmt::runtime("learner: worker '{}' silent for {} ms, forgotten{}"), it->first,
            std::chrono::duration_cast<std::chrono::milliseconds>(now - it->second.last_heard)
                .count(),
            suppressed > 0 ? fmt::format(" ({} more not logged)", suppressed) : "");
      }
      a2c_step_.Forget(it->first);
      a2c_answers_.erase(it->first);
      it = workers_.erase(it);
      forgot = true;
    } else {
      ++it;
    }
  }
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    if (forgot) workers_alive_ = static_cast<int>(workers_.size());
    // The transport counts on this thread; other threads read the copy.
    refused_handshakes_ = transport_->denied_handshakes();
  }
  // A forgotten worker, or the deadline, may complete the step.
  if (options_.algorithm == Algorithm::kA2c) {
    MaybeStepA2c();
    AnswerPushes();
  }
  PublishWorkers(now);

  if (finished_) return;
  trainer_->SetPeers(Peers());
  trainer_->Periodic();
}

PeerCounters LearnerService::Peers() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return {.workers_alive = workers_alive_,
          .workers_seen = workers_seen_,
          .rejected_undecodable = invalid_,
          .malformed_frames = malformed_,
          .pushes = pushes_,
          .a2c_left_out = a2c_left_out_,
          .rejected_outlier = outliers_,
          .rejected_implausible = implausible_,
          .registrations_refused = registrations_refused_,
          .refused_handshakes = refused_handshakes_};
}

Status LearnerService::Finish(const std::string& reason) {
  if (finished_) return Status::Ok();
  trainer_->SetPeers(Peers());
  trainer_->Stop(reason);
  finished_ = true;
  LogCost(stats());
  spdlog::info(fmt::runtime("learner: stopping ({}), telling {} workers"), trainer_->stop_reason(),
               workers_.size());
  for (const auto& [id, worker] : workers_) SendStop(worker.peer);
  a2c_answers_.clear();
  // Late frames are answered for the drain time, or until no connection is left: the
  // workers told have gone, and nobody else can still ask.
  constexpr std::chrono::milliseconds kDrainSlice{5};
  const auto drain_end = Clock::now() + learner_.drain;
  while (Clock::now() < drain_end && transport_->open_connections() != 0) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(drain_end - Clock::now());
    auto received = transport_->Receive(std::min(left, kDrainSlice));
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

void LearnerService::LogCost(const LearnerStats& stats) const {
  ServiceCost cost;
  cost.pushes = stats.pushes;
  cost.seconds = first_registered_ ? SecondsBetween(*first_registered_, Clock::now()) : 0.0;
  cost.cpu_seconds = ProcessCpuSeconds() - cpu_seconds_at_start_;
  cost.evaluation_seconds = stats.evaluation_seconds;
  cost.a2c_left_out = stats.a2c_left_out;
  spdlog::info(fmt::runtime("learner: {}"), CostLine(cost));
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
  reply->set_refused_handshakes(transport_->denied_handshakes());
  reply->set_rejected_outlier(s.rejected_outlier);
  reply->set_rejected_implausible(s.rejected_implausible);
  reply->set_registrations_refused(s.registrations_refused);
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
  stats.rejected_outlier = reply.rejected_outlier();
  stats.rejected_implausible = reply.rejected_implausible();
  stats.registrations_refused = reply.registrations_refused();
  stats.refused_handshakes = reply.refused_handshakes();
  return stats;
}

std::string ProgressLine(const wire::StatsReply& stats) {
  return ProgressLine(StatsFromWire(stats));
}

}  // namespace taxirl
