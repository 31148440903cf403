#include "worker/worker_service.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <thread>

#include "common/cli/cli.h"
#include "common/wire/experience_codec.h"
#include "worker/rules/experience_actor.h"
#include "worker/rules/learning_rules.h"

namespace taxirl {
namespace {

using Clock = std::chrono::steady_clock;

std::string DefaultWorkerId() {
  char host[256] = {};
  if (gethostname(host, sizeof(host) - 1) != 0) host[0] = '\0';
  return std::string("worker-") + (host[0] ? host : "host") + "-" + std::to_string(getpid());
}

}  // namespace

Status WorkerOptions::Validate() const {
  if (connect.empty()) {
    return Status::InvalidArgument("connect: required the learner's endpoint, got nothing");
  }
  if (curve_key.empty() != curve_server_key.empty()) {
    return Status::InvalidArgument(
        "curve-key and curve-server-key: required both (CURVE on) or neither, got only one");
  }
  if (!(give_up_seconds >= 0)) {
    return Status::InvalidArgument("give-up-after: required >= 0 seconds (0: never)");
  }
  return Status::Ok();
}

void AddWorkerOptions(CLI::App* app, WorkerOptions* options) {
  {
    const cli::HelpGroup run(app, cli::kRunGroup);
    app->add_option("--seed", options->seed, "Seed of this worker's games and actions")
        ->capture_default_str();
  }
  const cli::HelpGroup service(app, cli::kServiceGroup);
  app->add_option("--connect", options->connect, "The learner's endpoint")->capture_default_str();
  app->add_option("--id", options->id, "Worker name, unique per worker (default: host and pid)");
  cli::AddChoiceOption(
      app, "--gradient-encoding",
      {{"auto", GradientEncoding::kSparseWhenSmaller}, {"dense", GradientEncoding::kDense}},
      &options->gradient_encoding,
      "auto: the one-hot first layer as the rows touched when smaller; dense");
  app->add_option("--curve-key", options->curve_key, "CURVE key pair of this worker (taxi keygen)");
  app->add_option("--curve-server-key", options->curve_server_key,
                  "The learner's public key file (its .pub)");
  app->add_option("--give-up-after", options->give_up_seconds,
                  "Exit after the learner has been unreachable this many seconds (0: never)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

WorkerService::WorkerService(const WorkerOptions& options,
                             std::unique_ptr<ClientTransport> transport)
    : options_(options),
      id_(options.id.empty() ? DefaultWorkerId() : options.id),
      transport_(std::move(transport)) {}

Result<std::unique_ptr<WorkerService>> WorkerService::Create(
    const WorkerOptions& options, std::unique_ptr<ClientTransport> transport) {
  if (Status status = options.Validate(); !status.ok()) return status;
  return std::unique_ptr<WorkerService>(new WorkerService(options, std::move(transport)));
}

Status WorkerService::Send(wire::Envelope* envelope) {
  EncodeEnvelope(envelope, &frame_);
  if (static_cast<int64_t>(frame_.size()) > frame_limit_) {
    return Status::FailedPrecondition("message of " + std::to_string(frame_.size()) +
                                      " bytes; required <= " + std::to_string(frame_limit_) +
                                      " (the learner's frame limit for " + shape_.Describe() +
                                      "): the learner would drop it");
  }
  last_sent_ = Clock::now();
  Status status = transport_->Send(frame_);
  // A full queue means the learner is not reading: the liveness timer will reconnect.
  if (status.code() == Status::Code::kUnavailable) return Status::Ok();
  return status;
}

Result<WorkerService::Wait> WorkerService::Await(wire::Envelope::BodyCase wanted,
                                                 const std::atomic<bool>* interrupted,
                                                 Blocking blocking) {
  auto last_heard = Clock::now();
  const auto silence = heartbeat_interval_ * heartbeat_liveness_;
  while (true) {
    if (interrupted != nullptr && interrupted->load()) return Wait::kInterrupted;
    const auto now = Clock::now();
    if (now - last_heard > silence) return Wait::kLost;
    if (now - last_sent_ >= heartbeat_interval_ && train_) {
      out_.Clear();
      out_.mutable_heartbeat()->set_worker_id(id_);
      if (Status status = Send(&out_); !status.ok()) return status;
    }
    const auto until_heartbeat = std::chrono::duration_cast<std::chrono::milliseconds>(
        last_sent_ + heartbeat_interval_ - now);
    auto frame = transport_->Receive(
        blocking == Blocking::kNo
            ? std::chrono::milliseconds(0)
            : std::clamp(until_heartbeat, std::chrono::milliseconds(1), heartbeat_interval_));
    if (!frame.ok()) return frame.status();
    if (!frame->has_value()) {
      if (blocking == Blocking::kNo) return Wait::kNothing;
      continue;
    }
    last_heard = Clock::now();
    unreachable_since_.reset();
    if (Status status = DecodeEnvelope(**frame, &in_); !status.ok()) {
      spdlog::warn(fmt::runtime("worker {}: bad frame from the learner: {}"), id_,
                   status.message());
      continue;
    }
    if (in_.body_case() == wanted) return Wait::kGot;
    switch (in_.body_case()) {
      case wire::Envelope::kHeartbeat:
        break;
      case wire::Envelope::kStop:
        stats_.stop_reason = in_.stop().reason();
        return Wait::kStop;
      case wire::Envelope::kAck:
      case wire::Envelope::kWeightsReply:
        // A late answer to a push from before a reconnect: the next one counts.
        break;
      case wire::Envelope::kError:
        if (in_.error().code() == wire::Error::ERROR_NOT_REGISTERED) return Wait::kNotRegistered;
        // Refused for now (its id still held by its previous connection, a full table):
        // registering again after the back-off is the answer.
        if (in_.error().code() == wire::Error::ERROR_BUSY) {
          spdlog::info(fmt::runtime("worker {}: {}"), id_, in_.error().message());
          return Wait::kNotRegistered;
        }
        return Status::FailedPrecondition("the learner refused this worker: " +
                                          in_.error().message());
      default:
        spdlog::warn(fmt::runtime("worker {}: unexpected message {} from the learner"), id_,
                     static_cast<int>(in_.body_case()));
    }
  }
}

Status WorkerService::Register(const wire::RegisterReply& reply) {
  auto game = GameFromProto(reply.game());
  if (!game.ok()) return game.status();
  auto shape = ShapeFromProto(reply.shape(), game->game);
  if (!shape.ok()) return shape.status();
  TrainOptions train;
  train.game = *game;
  train.encoding = shape->encoding;
  train.hidden = shape->hidden;
  train.activation = shape->activation;
  if (Status status = TrainOptionsFromWire(reply.train_options(), &train); !status.ok()) {
    return status;
  }
  if (reply.heartbeat_interval_ms() < 1 || reply.heartbeat_liveness() < 1) {
    return Status::InvalidArgument("wanted a positive heartbeat interval and liveness, got " +
                                   std::to_string(reply.heartbeat_interval_ms()) + " ms x " +
                                   std::to_string(reply.heartbeat_liveness()));
  }
  heartbeat_interval_ = std::chrono::milliseconds(reply.heartbeat_interval_ms());
  heartbeat_liveness_ = reply.heartbeat_liveness();
  // The same run after a reconnect keeps its rule, so its random streams go on.
  const bool same = train_ && *shape == shape_ && train_->algorithm == train.algorithm;
  if (!same) {
    // A rule that learns from experience only acts here; the learner computes the update.
    if (LearnsFromExperience(train.algorithm)) {
      actor_ = std::make_unique<ExperienceActor>(train, options_.seed);
      rule_.reset();
    } else {
      rule_ = MakeLearningRule(train, options_.seed);
      actor_.reset();
    }
  }
  auto frame_limit = FrameLimitBytes(*shape);
  if (!frame_limit.ok()) return frame_limit.status();
  frame_limit_ = *frame_limit;
  shape_ = *shape;
  train_ = train;
  return Status::Ok();
}

Status WorkerService::TakeWeights(const wire::WeightsReply& reply) {
  Eigen::VectorXf* weights = actor_ != nullptr ? actor_->weights_buffer() : rule_->weights_buffer();
  if (Status status = DecodeWeights(reply, shape_.num_parameters(), weights); !status.ok()) {
    return status;
  }
  version_ = reply.version();
  ++stats_.weights_received;
  return Status::Ok();
}

void WorkerService::ComputePush() {
  if (actor_ != nullptr) {
    actor_->Collect(&experience_);
  } else {
    rule_->ComputePush(&gradient_);
  }
  computed_from_ = version_;
}

Result<bool> WorkerService::Reconnect(const std::atomic<bool>* interrupted) {
  const auto now = Clock::now();
  if (!unreachable_since_) unreachable_since_ = now;
  if (options_.give_up_seconds > 0 &&
      std::chrono::duration<double>(now - *unreachable_since_).count() >=
          options_.give_up_seconds) {
    return false;
  }
  spdlog::warn(fmt::runtime("worker {}: learner silent, reconnecting in {} ms"), id_,
               reconnect_delay_.count());
  // The back-off wait, interruptible: a signal must not wait for the full delay.
  const auto wake = Clock::now() + reconnect_delay_;
  while (Clock::now() < wake && !(interrupted != nullptr && interrupted->load())) {
    std::this_thread::sleep_for(
        std::min<Clock::duration>(std::chrono::milliseconds(20), wake - Clock::now()));
  }
  reconnect_delay_ = std::min(reconnect_delay_ * 2, kMaxReconnectDelay);
  ++stats_.reconnects;
  if (Status status = transport_->Reconnect(); !status.ok()) return status;
  return true;
}

Result<WorkerService::Wait> WorkerService::TakeAnswers(size_t keep,
                                                       const std::atomic<bool>* interrupted) {
  while (!in_flight_.empty()) {
    const Blocking blocking = in_flight_.size() > keep ? Blocking::kYes : Blocking::kNo;
    const auto waiting = Clock::now();
    auto wait = Await(wire::Envelope::kAck, interrupted, blocking);
    if (blocking == Blocking::kYes) {
      stats_.seconds_waiting += std::chrono::duration<double>(Clock::now() - waiting).count();
    }
    if (!wait.ok() || *wait == Wait::kNothing) return wait;
    if (*wait != Wait::kGot) return wait;
    const wire::Ack& ack = in_.ack();
    // Answers come in push order: this one is the oldest push's.
    stats_.staleness_sum +=
        static_cast<int64_t>(ack.version()) - static_cast<int64_t>(in_flight_.front());
    in_flight_.pop_front();
    switch (ack.verdict()) {
      case wire::Ack::VERDICT_APPLIED:
        ++stats_.applied;
        break;
      case wire::Ack::VERDICT_STALE:
        ++stats_.rejected_stale;
        break;
      default:
        ++stats_.rejected_other;
        if (int64_t suppressed = 0; refused_log_.Allow(Clock::now(), &suppressed)) {
          spdlog::warn(
              fmt::runtime("worker {}: gradient refused: {}{}"), id_, ack.reason(),
              suppressed > 0 ? fmt::format(" ({} more refusals not logged)", suppressed) : "");
        }
    }
    if (!ack.weights_follow()) continue;
    // Right behind the Ack, in the same message.
    const auto weights_waiting = Clock::now();
    wait = Await(wire::Envelope::kWeightsReply, interrupted);
    stats_.seconds_waiting += std::chrono::duration<double>(Clock::now() - weights_waiting).count();
    if (!wait.ok() || *wait != Wait::kGot) return wait;
    if (Status status = TakeWeights(in_.weights_reply()); !status.ok()) return status;
  }
  return Wait::kNothing;
}

Result<WorkerService::Wait> WorkerService::Join(const std::atomic<bool>* interrupted) {
  in_flight_.clear();  // answers to a connection that is gone do not come
  out_.Clear();
  wire::Register* request = out_.mutable_register_();
  request->set_worker_id(id_);
  request->set_seed(options_.seed);
  if (Status status = Send(&out_); !status.ok()) return status;
  auto wait = Await(wire::Envelope::kRegisterReply, interrupted);
  if (!wait.ok() || *wait == Wait::kStop || *wait == Wait::kInterrupted) return wait;
  // Not let in (lost, its id still held, a full table): again after the back-off.
  if (*wait != Wait::kGot) return Wait::kLost;
  if (Status status = Register(in_.register_reply()); !status.ok()) return status;
  out_.Clear();
  out_.mutable_weights_request()->set_worker_id(id_);
  if (Status status = Send(&out_); !status.ok()) return status;
  wait = Await(wire::Envelope::kWeightsReply, interrupted);
  if (!wait.ok() || *wait == Wait::kStop || *wait == Wait::kInterrupted) return wait;
  // Lost again or forgotten: registered again at once.
  if (*wait != Wait::kGot) return Wait::kNotRegistered;
  if (Status status = TakeWeights(in_.weights_reply()); !status.ok()) return status;
  reconnect_delay_ = kInitialReconnectDelay;
  ++stats_.registrations;
  spdlog::info(fmt::runtime("worker {}: registered with {} at version {}"), id_, options_.connect,
               version_);
  return Wait::kGot;
}

Status WorkerService::Push() {
  out_.Clear();
  if (actor_ != nullptr) {
    wire::ExperiencePush* push = out_.mutable_experience_push();
    push->set_worker_id(id_);
    push->set_version(computed_from_);
    push->set_held_version(version_);
    push->set_want_weights(true);
    EncodeExperience(experience_, push);
    stats_.env_steps += experience_.env_steps();
    stats_.episodes += experience_.episodes_finished;
  } else {
    wire::GradientPush* push = out_.mutable_gradient_push();
    push->set_worker_id(id_);
    push->set_version(computed_from_);
    push->set_held_version(version_);
    push->set_want_weights(true);
    EncodeGradient(shape_, gradient_.gradient, options_.gradient_encoding, push);
    push->mutable_counters()->set_env_steps(gradient_.env_steps);
    push->mutable_counters()->set_episodes(gradient_.episodes_finished);
    push->mutable_counters()->set_sum_of_returns(gradient_.episode_return_sum);
    // The losses a rule does not report are NaN, and left out.
    if (std::isfinite(gradient_.policy_loss)) {
      push->mutable_counters()->set_policy_loss(gradient_.policy_loss);
    }
    if (std::isfinite(gradient_.value_loss)) {
      push->mutable_counters()->set_value_loss(gradient_.value_loss);
    }
    if (std::isfinite(gradient_.entropy)) push->mutable_counters()->set_entropy(gradient_.entropy);
    stats_.env_steps += gradient_.env_steps;
    stats_.episodes += gradient_.episodes_finished;
  }
  if (Status status = Send(&out_); !status.ok()) return status;
  ++stats_.pushes;
  stats_.bytes_pushed += static_cast<int64_t>(frame_.size());
  in_flight_.push_back(computed_from_);
  return Status::Ok();
}

Result<WorkerStats> WorkerService::Run(const std::atomic<bool>* interrupted) {
  std::optional<Clock::time_point> started;
  bool registered = false;
  auto finish = [&](const std::string& reason) {
    if (stats_.stop_reason.empty()) stats_.stop_reason = reason;
    if (started) stats_.seconds = std::chrono::duration<double>(Clock::now() - *started).count();
    return stats_;
  };
  while (true) {
    Result<Wait> wait = Wait::kNothing;
    if (!registered) {
      wait = Join(interrupted);
      registered = wait.ok() && *wait == Wait::kGot;
      if (registered && !started) started = Clock::now();
    } else {
      // a2c's synchronous step waits for every answer; a3c and vpg compute ahead.
      const size_t window =
          train_->algorithm == Algorithm::kA2c ? 0 : static_cast<size_t>(train_->pushes_in_flight);
      ComputePush();  // from the newest weights held, while up to `window` are in flight
      // Room for this push: the answers beyond the window are waited for.
      wait = TakeAnswers(window == 0 ? 0 : window - 1, interrupted);
      if (wait.ok() && *wait == Wait::kNothing) {
        if (Status status = Push(); !status.ok()) return status;
        // Window 0 waits for this push's answer; otherwise what has come is taken.
        wait = TakeAnswers(window, interrupted);
      }
    }
    if (!wait.ok()) return wait.status();
    if (*wait == Wait::kStop) return finish("stopped");
    if (*wait == Wait::kInterrupted) return finish("interrupted");
    if (*wait == Wait::kNotRegistered || *wait == Wait::kLost) registered = false;
    if (*wait == Wait::kLost) {
      auto again = Reconnect(interrupted);
      if (!again.ok()) return again.status();
      if (!*again) return finish("gave up");
    }
  }
}

}  // namespace taxirl
