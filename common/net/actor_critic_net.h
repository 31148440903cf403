// The actor-critic network of SPEC 5: an MLP body shared by a softmax policy head
// (kNumActions logits) and a linear value head, with a hand-written backward pass.
//
// Layout. The parameters are ONE flat Eigen::VectorXf, so that weights and gradients travel
// and are applied as one block. Layer l (0 = first hidden layer, the last one = the output
// layer of kNumOutputs = 6 logits + 1 value) is stored as its weight matrix followed by its
// bias b_l (out). Hidden layers store W_l (out x in, column-major: column i holds the
// weights leaving input unit i); the output layer stores its transpose (in x out: column k
// holds the weights into output k), so that a one-state forward pass is 7 contiguous dot
// products rather than a poorly vectorised 7-row product (7x faster). The first layer takes the
// active units of Observe() (observation.h): its pre-activation is b_0 plus the sum of the columns
// of W_0 of the active units, a column gather, never a dense product. Hidden layers apply tanh or
// ReLU; the output layer is linear.
//
// Invalid-action masking (SPEC 5): with Masking::kOn the logits of the actions outside the
// state's ActionMask are removed from the softmax, in acting, in the loss, in the entropy
// and in the greedy policy.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/base/random.h"
#include "common/base/status.h"
#include "common/game/action_choice.h"
#include "common/game/observation.h"
#include "common/game/taxi_world.h"

namespace taxirl {

enum class Activation { kTanh, kRelu };
std::string_view ActivationName(Activation activation);  // "tanh" or "relu"

enum class Masking { kOff, kOn };
std::string_view MaskingName(Masking masking);  // "off" or "on"

// Outputs of the network per state: the policy logits, then the value.
inline constexpr int kNumOutputs = kNumActions + 1;
inline constexpr int kValueOutput = kNumActions;

// The largest network: hidden widths and the number of hidden layers. Its parameters and
// Adam's two state vectors stay below a checkpoint's 2 GiB (common/checkpoint.h).
inline constexpr int kMaxHiddenWidth = 4096;
inline constexpr int kMaxHiddenLayers = 8;

// The shape of a network: what a checkpoint must match to load weights.
struct NetworkShape {
  Game game = Game::kThreePassengers;
  Encoding encoding = Encoding::kFeatures;
  // Widths of the hidden layers, at least one. No default: a run's shape comes from
  // TrainOptions::network_shape(), where the default widths are written, or from a checkpoint.
  std::vector<int> hidden;
  Activation activation = Activation::kRelu;

  int input_width() const { return ObservationWidth(game, encoding); }
  int num_layers() const { return static_cast<int>(hidden.size()) + 1; }  // with the output
  int layer_inputs(int layer) const;   // input width of layer `layer`
  int layer_outputs(int layer) const;  // output width (kNumOutputs for the last layer)
  int64_t num_parameters() const;
  // Offsets in the flat vector of W_layer and b_layer.
  int64_t weight_offset(int layer) const;
  int64_t bias_offset(int layer) const;
  // "features 22 -> 128 -> 128 -> 7, relu"
  std::string Describe() const;
  // Every width in [1, kMaxHiddenWidth], 1 to kMaxHiddenLayers hidden layers.
  Status Validate() const;

  bool operator==(const NetworkShape&) const = default;
};

// The network and its work space. Owns its parameters. Not thread-safe: one network per
// thread (Forward and Backward write to buffers held by the object).
class ActorCriticNet {
 public:
  // `shape` must be valid. `max_batch` (>= 1) is the most states one Forward may take.
  ActorCriticNet(const NetworkShape& shape, int max_batch);

  // The bytes of the work space a network of `shape` holds for `max_batch` columns (the
  // activations, deltas, outputs and observations; not the parameters), for a caller to
  // bound before it asks for them.
  static int64_t WorkSpaceBytes(const NetworkShape& shape, int64_t max_batch);

  const NetworkShape& shape() const { return shape_; }
  int max_batch() const { return max_batch_; }
  int64_t num_parameters() const { return parameters_.size(); }

  // PyTorch's default initialisation, from `seed`: every weight and bias uniform in
  // +-1/sqrt(fan_in), fan_in the layer's input width.
  void Initialize(uint64_t seed);
  const Eigen::VectorXf& parameters() const { return parameters_; }
  Eigen::VectorXf& mutable_parameters() { return parameters_; }
  // Copies `parameters`; its size must be num_parameters().
  void SetParameters(std::span<const float> parameters);

  // Views of one layer's stored weights (out x in; in x out for the output layer) and bias
  // in a flat vector of this shape.
  Eigen::Map<const Eigen::MatrixXf> Weights(const Eigen::VectorXf& flat, int layer) const;
  Eigen::Map<const Eigen::VectorXf> Bias(const Eigen::VectorXf& flat, int layer) const;
  Eigen::Map<Eigen::MatrixXf> Weights(Eigen::VectorXf& flat, int layer) const;
  Eigen::Map<Eigen::VectorXf> Bias(Eigen::VectorXf& flat, int layer) const;

  // Runs the network on states[0..n) into columns [first_column, first_column + n) of the
  // work space (first_column + n <= max_batch), keeping what Backward needs. The other
  // columns stay as they are, so that a rollout can act step by step and then call Backward
  // over all its steps without a second forward pass.
  void Forward(std::span<const int> states, int first_column = 0);
  void ForwardAt(int column, int state) { Forward(std::span<const int>(&state, 1), column); }

  // Outputs of the last forward pass of `column`: kNumActions logits then the value.
  const float* output(int column) const { return outputs_.col(column).data(); }
  float value(int column) const { return outputs_(kValueOutput, column); }

  // d loss / d output of `column` (kNumOutputs floats), to be filled before Backward.
  float* output_gradient(int column) { return output_gradients_.col(column).data(); }
  // Backpropagates output_gradient over columns [0, n) (as last forwarded) and ADDS
  // d loss / d parameters into *gradient (size num_parameters()).
  void Backward(int n, Eigen::VectorXf* gradient);

 private:
  NetworkShape shape_;
  int max_batch_;
  Eigen::VectorXf parameters_;
  // Per column: the sparse observation forwarded there.
  std::vector<SparseObservation> observations_;
  // activations_[l]: output of hidden layer l after its nonlinearity (width x max_batch).
  std::vector<Eigen::MatrixXf> activations_;
  Eigen::MatrixXf outputs_;              // kNumOutputs x max_batch
  Eigen::MatrixXf output_gradients_;     // kNumOutputs x max_batch
  std::vector<Eigen::MatrixXf> deltas_;  // d loss / d pre-activation of hidden layer l
};

// The softmax of `logits` over the actions `mask` allows (all of them with Masking::kOff);
// disallowed actions get probability 0. A mask that allows nothing is a programmer error.
void MaskedSoftmax(const float* logits, ActionMask mask, float* probabilities);
// log pi(action) of the masked softmax of `logits`, by log-sum-exp: finite for every
// allowed action, however unlikely.
float MaskedLogProbability(const float* logits, ActionMask mask, int action);
// The allowed action with the largest logit, the lowest index on ties.
int GreedyAction(const float* logits, ActionMask mask);
// The mask the policy uses in `state`: the game's ActionMask, or all actions when off.
ActionMask PolicyMask(int state, Masking masking);

// The policy part of the loss for one step, -advantage * log pi(action) - beta * H(pi),
// pi the masked softmax of `logits`: writes d loss / d logits (zero for masked actions) to
// logit_gradient[0, kNumActions) and returns H(pi); with `log_probability`, also writes
// log pi(action) there (for the reported policy loss).
float PolicyLossGradient(const float* logits, ActionMask mask, int action, float advantage,
                         float entropy_beta, float* logit_gradient,
                         float* log_probability = nullptr);

// The policies a network defines over every state of its game, in the formats
// ExactScorer (learner/tabular/exact_score.h) takes: the greedy action per state, and the action
// probabilities row-major num_states x kNumActions; both masked as `masking` says.
struct NetworkPolicies {
  std::vector<int> greedy;
  std::vector<double> probabilities;
};
NetworkPolicies ComputePolicies(ActorCriticNet* net, Masking masking);

// Scales `gradient` so that its L2 norm is at most `max_norm` (no-op when max_norm <= 0)
// and returns the norm before clipping.
double ClipGlobalNorm(Eigen::VectorXf* gradient, double max_norm);

// What a learning rule hands to whoever applies the update: one flat gradient of the loss
// (descend along it) and the counters of the experience it came from.
struct RolloutGradient {
  Eigen::VectorXf gradient;
  int64_t env_steps = 0;
  int64_t episodes_finished = 0;
  double episode_return_sum = 0.0;  // over episodes finished, in the game's own rewards
  // Means over the rollout's steps, for the metrics (not part of the update): the policy
  // loss -log pi(a|s) A, the value loss (R - V)^2 / 2 (before c_v) and the entropy H(pi).
  // NaN when the rule does not report them.
  double policy_loss = std::numeric_limits<double>::quiet_NaN();
  double value_loss = std::numeric_limits<double>::quiet_NaN();
  double entropy = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace taxirl
