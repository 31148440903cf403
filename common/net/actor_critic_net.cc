#include "common/net/actor_critic_net.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace taxirl {

namespace {

// A programmer error: the caller broke a documented precondition.
[[noreturn]] void Fail(const char* what) {
  std::fprintf(stderr, "actor_critic_net: %s\n", what);
  std::abort();
}

template <typename Block>
void Activate(Activation activation, Block&& block) {
  if (activation == Activation::kRelu) {
    block = block.cwiseMax(0.0f);
  } else {
    block = block.array().tanh().matrix();
  }
}

// delta *= f'(pre-activation), written with the activation's output h = f(pre).
template <typename Delta, typename Hidden>
void MultiplyByDerivative(Activation activation, const Hidden& h, Delta&& delta) {
  if (activation == Activation::kRelu) {
    delta = (h.array() > 0.0f).select(delta.array(), 0.0f).matrix();
  } else {
    delta.array() *= 1.0f - h.array().square();
  }
}

}  // namespace

std::string_view ActivationName(Activation activation) {
  return activation == Activation::kTanh ? "tanh" : "relu";
}

std::string_view MaskingName(Masking masking) { return masking == Masking::kOn ? "on" : "off"; }

int NetworkShape::layer_inputs(int layer) const {
  return layer == 0 ? input_width() : hidden[layer - 1];
}

int NetworkShape::layer_outputs(int layer) const {
  return layer == num_layers() - 1 ? kNumOutputs : hidden[layer];
}

int64_t NetworkShape::weight_offset(int layer) const {
  int64_t offset = 0;
  for (int l = 0; l < layer; ++l) {
    offset += static_cast<int64_t>(layer_inputs(l) + 1) * layer_outputs(l);
  }
  return offset;
}

int64_t NetworkShape::bias_offset(int layer) const {
  return weight_offset(layer) + static_cast<int64_t>(layer_inputs(layer)) * layer_outputs(layer);
}

int64_t NetworkShape::num_parameters() const { return weight_offset(num_layers()); }

std::string NetworkShape::Describe() const {
  std::string text = std::string(EncodingName(encoding)) + " " + std::to_string(input_width());
  for (int width : hidden) text += " -> " + std::to_string(width);
  text += " -> " + std::to_string(kNumOutputs) + ", " + std::string(ActivationName(activation));
  return text;
}

Status NetworkShape::Validate() const {
  if (hidden.empty() || static_cast<int>(hidden.size()) > kMaxHiddenLayers) {
    return Status::InvalidArgument("network: required 1 to " + std::to_string(kMaxHiddenLayers) +
                                   " hidden layers, got " + std::to_string(hidden.size()));
  }
  for (int width : hidden) {
    if (width < 1 || width > kMaxHiddenWidth) {
      return Status::InvalidArgument("network: required hidden widths in [1, " +
                                     std::to_string(kMaxHiddenWidth) + "], got " +
                                     std::to_string(width));
    }
  }
  return Status::Ok();
}

int64_t ActorCriticNet::WorkSpaceBytes(const NetworkShape& shape, int64_t max_batch) {
  // Per column: outputs_ and output_gradients_, activations_ and deltas_ of every hidden
  // layer, and the observation.
  int64_t floats_per_column = 2 * kNumOutputs;
  for (int width : shape.hidden) floats_per_column += 2 * int64_t{width};
  const int64_t bytes_per_column = floats_per_column * static_cast<int64_t>(sizeof(float)) +
                                   static_cast<int64_t>(sizeof(SparseObservation));
  return bytes_per_column * max_batch;
}

ActorCriticNet::ActorCriticNet(const NetworkShape& shape, int max_batch)
    : shape_(shape), max_batch_(max_batch) {
  if (!shape.Validate().ok()) Fail("invalid NetworkShape");
  if (max_batch < 1) Fail("max_batch must be >= 1");
  parameters_ = Eigen::VectorXf::Zero(shape.num_parameters());
  observations_.resize(max_batch);
  for (int width : shape.hidden) {
    activations_.push_back(Eigen::MatrixXf::Zero(width, max_batch));
    deltas_.push_back(Eigen::MatrixXf::Zero(width, max_batch));
  }
  outputs_ = Eigen::MatrixXf::Zero(kNumOutputs, max_batch);
  output_gradients_ = Eigen::MatrixXf::Zero(kNumOutputs, max_batch);
}

void ActorCriticNet::Initialize(uint64_t seed) {
  Rng rng(seed);
  for (int layer = 0; layer < shape_.num_layers(); ++layer) {
    const float bound = 1.0f / std::sqrt(static_cast<float>(shape_.layer_inputs(layer)));
    const int64_t begin = shape_.weight_offset(layer);
    const int64_t end = shape_.weight_offset(layer + 1);
    for (int64_t i = begin; i < end; ++i) {
      parameters_[i] = static_cast<float>((2.0 * rng.UniformDouble() - 1.0) * bound);
    }
  }
}

void ActorCriticNet::SetParameters(std::span<const float> parameters) {
  if (static_cast<int64_t>(parameters.size()) != num_parameters()) {
    Fail("SetParameters: wrong number of parameters");
  }
  if (parameters.data() != parameters_.data()) {
    std::copy(parameters.begin(), parameters.end(), parameters_.data());
  }
}

Eigen::Map<const Eigen::MatrixXf> ActorCriticNet::Weights(const Eigen::VectorXf& flat,
                                                          int layer) const {
  if (layer == shape_.num_layers() - 1) {
    return {flat.data() + shape_.weight_offset(layer), shape_.layer_inputs(layer),
            shape_.layer_outputs(layer)};
  }
  return {flat.data() + shape_.weight_offset(layer), shape_.layer_outputs(layer),
          shape_.layer_inputs(layer)};
}

Eigen::Map<const Eigen::VectorXf> ActorCriticNet::Bias(const Eigen::VectorXf& flat,
                                                       int layer) const {
  return {flat.data() + shape_.bias_offset(layer), shape_.layer_outputs(layer)};
}

Eigen::Map<Eigen::MatrixXf> ActorCriticNet::Weights(Eigen::VectorXf& flat, int layer) const {
  if (layer == shape_.num_layers() - 1) {
    return {flat.data() + shape_.weight_offset(layer), shape_.layer_inputs(layer),
            shape_.layer_outputs(layer)};
  }
  return {flat.data() + shape_.weight_offset(layer), shape_.layer_outputs(layer),
          shape_.layer_inputs(layer)};
}

Eigen::Map<Eigen::VectorXf> ActorCriticNet::Bias(Eigen::VectorXf& flat, int layer) const {
  return {flat.data() + shape_.bias_offset(layer), shape_.layer_outputs(layer)};
}

void ActorCriticNet::Forward(std::span<const int> states, int first_column) {
  const int n = static_cast<int>(states.size());
  if (first_column < 0 || first_column + n > max_batch_) Fail("Forward: batch too large");
  const int hidden_layers = static_cast<int>(shape_.hidden.size());

  // First layer: b_0 plus the columns of W_0 of the active units.
  const auto w0 = Weights(parameters_, 0);
  const auto b0 = Bias(parameters_, 0);
  for (int b = 0; b < n; ++b) {
    const int column = first_column + b;
    SparseObservation& obs = observations_[column];
    obs = Observe(shape_.game, shape_.encoding, states[b]);
    auto h = activations_[0].col(column);
    h = b0;
    for (int i = 0; i < obs.size; ++i) h += w0.col(obs.active[i]);
  }
  Activate(shape_.activation, activations_[0].middleCols(first_column, n));

  for (int layer = 1; layer < hidden_layers; ++layer) {
    auto h = activations_[layer].middleCols(first_column, n);
    h.noalias() = Weights(parameters_, layer) * activations_[layer - 1].middleCols(first_column, n);
    h.colwise() += Bias(parameters_, layer);
    Activate(shape_.activation, h);
  }

  auto out = outputs_.middleCols(first_column, n);
  out.noalias() = Weights(parameters_, hidden_layers).transpose() *
                  activations_[hidden_layers - 1].middleCols(first_column, n);
  out.colwise() += Bias(parameters_, hidden_layers);
}

void ActorCriticNet::Backward(int n, Eigen::VectorXf* gradient) {
  if (n < 0 || n > max_batch_) Fail("Backward: batch too large");
  if (gradient->size() != num_parameters()) Fail("Backward: gradient of the wrong size");
  const int last = shape_.num_layers() - 1;

  // Output layer: linear, its weights stored transposed (in x out).
  const auto g_out = output_gradients_.leftCols(n);
  Weights(*gradient, last).noalias() += activations_[last - 1].leftCols(n) * g_out.transpose();
  Bias(*gradient, last) += g_out.rowwise().sum();
  auto delta = deltas_[last - 1].leftCols(n);
  delta.noalias() = Weights(parameters_, last) * g_out;
  MultiplyByDerivative(shape_.activation, activations_[last - 1].leftCols(n), delta);

  // Hidden layers, from the top down to the second.
  for (int layer = last - 1; layer >= 1; --layer) {
    const auto d = deltas_[layer].leftCols(n);
    Weights(*gradient, layer).noalias() += d * activations_[layer - 1].leftCols(n).transpose();
    Bias(*gradient, layer) += d.rowwise().sum();
    auto below = deltas_[layer - 1].leftCols(n);
    below.noalias() = Weights(parameters_, layer).transpose() * d;
    MultiplyByDerivative(shape_.activation, activations_[layer - 1].leftCols(n), below);
  }

  // First layer: scatter each column's delta into the columns of its active units.
  const auto d0 = deltas_[0].leftCols(n);
  auto gw0 = Weights(*gradient, 0);
  for (int b = 0; b < n; ++b) {
    const SparseObservation& obs = observations_[b];
    for (int i = 0; i < obs.size; ++i) gw0.col(obs.active[i]) += d0.col(b);
  }
  Bias(*gradient, 0) += d0.rowwise().sum();
}

void MaskedSoftmax(const float* logits, ActionMask mask, float* probabilities) {
  float max_logit = -std::numeric_limits<float>::infinity();
  for (int a = 0; a < kNumActions; ++a) {
    if (mask.allows(a)) max_logit = std::max(max_logit, logits[a]);
  }
  if (mask.bits() == 0) Fail("MaskedSoftmax: the mask allows no action");
  float sum = 0.0f;
  for (int a = 0; a < kNumActions; ++a) {
    probabilities[a] = mask.allows(a) ? std::exp(logits[a] - max_logit) : 0.0f;
    sum += probabilities[a];
  }
  const float inverse = 1.0f / sum;
  for (int a = 0; a < kNumActions; ++a) probabilities[a] *= inverse;
}

int GreedyAction(const float* logits, ActionMask mask) {
  float best = -std::numeric_limits<float>::infinity();
  int allowed = 0;
  for (int a = 0; a < kNumActions; ++a) {
    if (!mask.allows(a)) continue;
    best = std::max(best, logits[a]);
    ++allowed;
  }
  if (allowed == 0) Fail("GreedyAction: the mask allows no action");
  int first_allowed = -1;
  for (int a = 0; a < kNumActions; ++a) {
    if (!mask.allows(a)) continue;
    if (TiesWithBest(logits[a], best)) return a;
    if (first_allowed < 0) first_allowed = a;
  }
  // NaN logits (diverged weights) tie with nothing, so the loop can end without an action;
  // the first allowed action keeps the caller in range, and its scores say the rest.
  return first_allowed;
}

ActionMask PolicyMask(int state, Masking masking) {
  return masking == Masking::kOn ? ComputeActionMask(DecodeState(state)) : ActionMask::All();
}

float MaskedLogProbability(const float* logits, ActionMask mask, int action) {
  float max_logit = -std::numeric_limits<float>::infinity();
  for (int a = 0; a < kNumActions; ++a) {
    if (mask.allows(a)) max_logit = std::max(max_logit, logits[a]);
  }
  float sum = 0.0f;
  for (int a = 0; a < kNumActions; ++a) {
    if (mask.allows(a)) sum += std::exp(logits[a] - max_logit);
  }
  return logits[action] - max_logit - std::log(sum);
}

float PolicyLossGradient(const float* logits, ActionMask mask, int action, float advantage,
                         float entropy_beta, float* logit_gradient, float* log_probability) {
  float max_logit = -std::numeric_limits<float>::infinity();
  for (int a = 0; a < kNumActions; ++a) {
    if (mask.allows(a)) max_logit = std::max(max_logit, logits[a]);
  }
  float p[kNumActions];
  float sum = 0.0f;
  for (int a = 0; a < kNumActions; ++a) {
    p[a] = mask.allows(a) ? std::exp(logits[a] - max_logit) : 0.0f;
    sum += p[a];
  }
  const float log_sum = std::log(sum);
  float log_p[kNumActions];
  float entropy = 0.0f;
  for (int a = 0; a < kNumActions; ++a) {
    if (!mask.allows(a)) continue;
    p[a] /= sum;
    log_p[a] = logits[a] - max_logit - log_sum;
    entropy -= p[a] * log_p[a];
  }
  if (log_probability != nullptr) *log_probability = log_p[action];
  // d(-A log p_a)/dz_j = -A (delta_aj - p_j);  d(-beta H)/dz_j = beta p_j (log p_j + H).
  for (int a = 0; a < kNumActions; ++a) {
    if (!mask.allows(a)) {
      logit_gradient[a] = 0.0f;
      continue;
    }
    const float indicator = a == action ? 1.0f : 0.0f;
    logit_gradient[a] =
        -advantage * (indicator - p[a]) + entropy_beta * p[a] * (log_p[a] + entropy);
  }
  return entropy;
}

NetworkPolicies ComputePolicies(ActorCriticNet* net, Masking masking) {
  const int num_states = NumStates(net->shape().game);
  NetworkPolicies policies;
  policies.greedy.resize(num_states);
  policies.probabilities.resize(static_cast<size_t>(num_states) * kNumActions);
  std::vector<int> states(net->max_batch());
  float p[kNumActions];
  for (int first = 0; first < num_states; first += net->max_batch()) {
    const int n = std::min(net->max_batch(), num_states - first);
    for (int b = 0; b < n; ++b) states[b] = first + b;
    net->Forward(std::span<const int>(states.data(), n));
    for (int b = 0; b < n; ++b) {
      const int state = first + b;
      const ActionMask mask = PolicyMask(state, masking);
      policies.greedy[state] = GreedyAction(net->output(b), mask);
      MaskedSoftmax(net->output(b), mask, p);
      for (int a = 0; a < kNumActions; ++a) {
        policies.probabilities[static_cast<size_t>(state) * kNumActions + a] = p[a];
      }
    }
  }
  return policies;
}

double ClipGlobalNorm(Eigen::VectorXf* gradient, double max_norm) {
  // The float sum of squares is the fast path; it overflows at values near 1e19 (an inf
  // norm would scale the gradient to zero) and underflows below 1e-19, and then the sum is
  // taken again in double, where neither can happen.
  double norm = std::sqrt(static_cast<double>(gradient->squaredNorm()));
  if (!std::isfinite(norm) || norm == 0.0) norm = std::sqrt(gradient->cast<double>().squaredNorm());
  if (max_norm > 0.0 && norm > max_norm) {
    const double factor = max_norm / norm;
    if (factor >= 1e-30) {
      *gradient *= static_cast<float>(factor);
    } else {  // below a float's comfortable range: scaled in double
      *gradient = (gradient->cast<double>() * factor).cast<float>();
    }
  }
  return norm;
}

}  // namespace taxirl
