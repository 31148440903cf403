// PushAdmission: the learner's rules for what one worker's gradient push may claim and
// carry, so that no peer can stop, stall or poison a run (SPEC 6).
//
// Three checks, all before anything of the push is used:
//   - Counters (CheckCounters): the env steps, episodes and sum of returns a push reports
//     must fit what its rollouts can hold: env steps in [1, rollouts x steps per rollout],
//     episodes in [0, env steps], the sum of returns finite and within episodes x the
//     range of an episode's return (time limit x the smallest and largest reward of one
//     step). A push that fails is rejected whole; its counters are never added.
//   - The gradient (CheckGradient): every value finite, the L2 norm computed without
//     overflow or underflow (StableNorm: no overflow at 1e30, no zero at 1e-40), and the
//     norm not an outlier. The
//     rule: once `warmup` gradients were accepted, a gradient whose norm exceeds
//     `outlier_multiple` x the median norm of the last `window` accepted ones is rejected.
//     A real gradient's norm moves slowly as training goes; an injected one (all ones, 1e17)
//     is orders of magnitude off. Accepted norms feed the window (Accepted()).
//   - The gradient's structure (CheckPolicyHead): every loss a learning rule descends is a
//     function of the policy pi = softmax(logits) (-A log pi(a), the entropy bonus) plus the
//     value loss, and d f(pi) / d logits sums to zero over the actions at every step
//     (masked actions get zero). The policy head's weights into logit k are
//     sum_t h_i(t) g_k(t), so for every hidden unit i the gradients of its weights into
//     the kNumActions logits sum to zero, and so do those of the logits' biases. A real
//     gradient of a3c, a2c or vpg holds this to float rounding whatever its norm; an
//     injected one does not (2,000 all-ones pushes of a real gradient's norm, applied,
//     destroy a solved model). It is a filter against gradients not
//     computed by a rule, not a proof that one was: the hidden layers and the value head
//     have no such identity.
//
// The caller applies a push only after both checks said yes, and reports a rejected
// gradient as rejected, never as applied.
//
// Thread safety: not thread-safe; the learner's one serving thread owns it.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/net/actor_critic_net.h"
#include "common/training/train_options.h"

namespace taxirl {

struct PushLimits {
  int64_t max_env_steps = 0;      // per push
  double min_episode_return = 0;  // of one episode, in game rewards
  double max_episode_return = 0;

  // The limits for pushes of at most `max_rollouts_per_push` rollouts of `options`'
  // learning rule: a3c t_max steps, a2c a2c_envs x a2c_steps, vpg vpg_episodes x time_limit.
  static PushLimits For(const TrainOptions& options, int max_rollouts_per_push);
};

struct GradientRule {
  int window = 64;  // accepted norms the median is taken over
  int warmup = 16;  // accepted gradients before the outlier rule applies
  // Reject a norm above this x the median. Real gradients' norms vary by more than 10x
  // (a2c on classic had 10% of its gradients refused at 10x and never solved), so the rule
  // is for gross injections (1e17, 1e30); clipping (grad_clip) bounds the rest.
  double outlier_multiple = 1000.0;

  // CheckPolicyHead's tolerance, per hidden unit i (and the biases):
  //   |sum_k G_ik| <= head_sum_relative * sum_k |G_ik| + head_sum_floor * |G|,
  // |G| the L2 norm of the whole gradient. Why these values: each step's logit gradient
  // sums to zero within a few float ulps of its size, and G_ik is a float sum over the
  // push's steps (20 for one a3c rollout, 320 for 16 summed, 80 for an a2c step, thousands
  // for vpg's episodes), each term rounded to ~6e-8 relative. A row whose terms cancel
  // across steps (a unit barely active, advantages of both signs) keeps the rounding of
  // its large terms in a small sum: real gradients showed |sum| up to 2% of sum |G| in such
  // rows, but never more than 1e-9 |G| beyond the relative term. And a policy so confident
  // that the other actions' probabilities round away next to 1 gives steps whose logit
  // gradient does not sum to zero in float at all; those are ~1e-20 of the gradient, whose
  // norm the value loss carries. So: 1e-3 relative, plus a millionth of the norm; the
  // worst real gradient of tests/learner/service/push_admission_test.cc uses about 1% of that.
  // The floor is relative to the gradient's own norm, not a fixed number, because RMSProp
  // and Adam divide the scale out (an all-ones gradient times 1e-9 would steer them as
  // the plain one does), and an all-ones gradient fails at any scale: |sum| = sum |G|.
  double head_sum_relative = 1e-3;
  double head_sum_floor = 1e-6;  // of |G|
};

// The L2 norm of `values`: summed in float (vectorised, relative error ~1e-6) unless that
// overflows or underflows, then in double, where a float's square (1e-90 to 1e77) and a
// sum of 2^30 of them fit; so no overflow at 1e30 and no zero at 1e-40. +inf when any
// value is not finite.
double StableNorm(std::span<const float> values);

class PushAdmission {
 public:
  // `shape` is the network the gradients are of (where its policy head lies).
  PushAdmission(const PushLimits& limits, const GradientRule& rule, const NetworkShape& shape);

  // OK, or InvalidArgument saying which counter is out of what bound.
  Status CheckCounters(int64_t env_steps, int64_t episodes, double sum_of_returns) const;

  // OK (with the norm through `norm` when not null), or InvalidArgument: not finite, or an
  // outlier by the rule above. Counts the outliers.
  Status CheckGradient(std::span<const float> gradient, double* norm = nullptr);

  // OK, or InvalidArgument naming the head row whose actions' gradients do not sum to
  // zero within the rule's tolerance (above). `gradient` must be finite and of the shape's
  // size (CheckGradient and DecodeGradient say so first); `norm` its L2 norm, as
  // CheckGradient gave it (computed once per push). Counts the implausible ones.
  Status CheckPolicyHead(std::span<const float> gradient, double norm);

  // Feeds the norm of a gradient that was applied into the window.
  void Accepted(double norm);

  int64_t outliers() const { return outliers_; }
  int64_t implausible() const { return implausible_; }
  // The median of the window; 0 while it is empty.
  double MedianNorm() const;

 private:
  PushLimits limits_;
  GradientRule rule_;
  NetworkShape shape_;
  // The last `window` accepted norms, a ring (next_ is where the next one goes), and a
  // scratch copy for the median: allocated once, nothing per push.
  std::vector<double> recent_norms_;
  size_t next_ = 0;
  mutable std::vector<double> sorted_;
  int64_t accepted_ = 0;
  int64_t outliers_ = 0;
  int64_t implausible_ = 0;
};

}  // namespace taxirl
