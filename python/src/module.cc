// _taxirl: the C++ engine as a Python extension (pybind11). Thin on purpose: the game,
// the model, the solvers and the exact scorer are the library's own (common/, learner/);
// this file converts arguments, checks shapes and dtypes, and turns a Status into an
// exception (InvalidArgument -> ValueError, anything else -> RuntimeError). The
// Gymnasium-facing classes (spaces, make(), vector(), score()) are python/taxirl/*.py.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "common/game/render.h"
#include "common/game/tabular_model.h"
#include "common/game/taxi_world.h"
#include "learner/tabular/bellman_model.h"
#include "learner/tabular/exact_score.h"
#include "learner/tabular/policy_iteration.h"
#include "learner/tabular/value_iteration.h"
#include "python/src/vector_env.h"

namespace py = pybind11;

namespace taxirl::python {
namespace {

[[noreturn]] void Throw(const Status& status) {
  if (status.code() == Status::Code::kInvalidArgument) throw py::value_error(status.message());
  throw std::runtime_error(status.message());
}

template <typename T>
T Unwrap(Result<T> result) {
  if (!result.ok()) Throw(result.status());
  return std::move(result).value();
}

std::string Repr(py::handle value) { return py::repr(value).cast<std::string>(); }
std::string TypeName(py::handle value) {
  return py::str(py::type::handle_of(value).attr("__name__")).cast<std::string>();
}

// A shape as Python prints a tuple: "()", "(3,)", "(4, 1)".
std::string ShapeText(const py::ssize_t* dims, size_t count) {
  std::string text = "(";
  for (size_t i = 0; i < count; ++i) text += (i > 0 ? ", " : "") + std::to_string(dims[i]);
  return text + (count == 1 ? ",)" : ")");
}
std::string ShapeText(const py::array& array) {
  return ShapeText(array.shape(), static_cast<size_t>(array.ndim()));
}

std::string DtypeText(const py::array& array) { return py::str(array.dtype()).cast<std::string>(); }

// numpy's view of `array`, or `value` converted by numpy.asarray.
py::array AsArray(py::handle value) {
  if (py::isinstance<py::array>(value)) return py::reinterpret_borrow<py::array>(value);
  return py::module_::import("numpy").attr("asarray")(value);
}

// An integer array of `shape`, as a C-contiguous array of T (copied only when the dtype
// or layout differs). Refuses other shapes (ValueError) and non-integer dtypes (TypeError).
template <typename T>
py::array_t<T, py::array::c_style> IntegerArray(const char* name, py::handle value,
                                                const std::vector<py::ssize_t>& shape) {
  const py::array array = AsArray(value);
  const char kind = array.dtype().kind();
  if (kind != 'i' && kind != 'u') {
    throw py::type_error(std::string(name) + ": required an integer array, got dtype " +
                         DtypeText(array));
  }
  bool same = array.ndim() == static_cast<py::ssize_t>(shape.size());
  for (size_t i = 0; same && i < shape.size(); ++i) same = array.shape(i) == shape[i];
  if (!same) {
    throw py::value_error(std::string(name) + ": required shape " +
                          ShapeText(shape.data(), shape.size()) + ", got " + ShapeText(array));
  }
  auto converted = py::array_t<T, py::array::c_style>::ensure(array);
  if (converted) return converted;
  // numpy casts only what always fits (not uint64 to int64): values within T's range are
  // converted one by one, others refused.
  if (array.size() > 0) {
    const py::int_ lowest(std::numeric_limits<T>::min()), highest(std::numeric_limits<T>::max());
    if (array.attr("min")().cast<py::int_>() < lowest ||
        array.attr("max")().cast<py::int_>() > highest) {
      throw py::type_error(std::string(name) + ": required integers in [" +
                           std::to_string(std::numeric_limits<T>::min()) + ", " +
                           std::to_string(std::numeric_limits<T>::max()) + "], got dtype " +
                           DtypeText(array) + " with values outside");
    }
  }
  converted = py::array_t<T, py::array::c_style>::ensure(array.attr("astype")(py::dtype::of<T>()));
  if (!converted) {
    throw py::type_error(std::string(name) + ": cannot convert dtype " + DtypeText(array) + " to " +
                         std::string(py::str(py::dtype::of<T>())));
  }
  return converted;
}

// A seed as Gymnasium takes it: None, or an integer in [0, 2^64).
std::optional<uint64_t> ParseSeed(py::handle seed) {
  if (seed.is_none()) return std::nullopt;
  PyObject* index = PyNumber_Index(seed.ptr());
  if (index == nullptr) {
    PyErr_Clear();
    throw py::type_error("seed: required None or an integer, got " + Repr(seed) + " (" +
                         TypeName(seed) + ")");
  }
  const py::object number = py::reinterpret_steal<py::object>(index);
  const unsigned long long value = PyLong_AsUnsignedLongLong(number.ptr());
  if (value == static_cast<unsigned long long>(-1) && PyErr_Occurred()) {
    PyErr_Clear();
    throw py::value_error("seed: required an integer in [0, 2^64), got " + Repr(seed));
  }
  return value;
}

uint64_t EntropySeed() {
  std::random_device device;
  return (static_cast<uint64_t>(device()) << 32) ^ device();
}

// `value` as an integer if it is one (a Python int, a numpy integer: anything with
// __index__); one too large for 64 bits comes back as LLONG_MAX, out of every range.
std::optional<long long> AsInteger(py::handle value) {
  long long result;
  if (PyLong_CheckExact(value.ptr())) {
    result = PyLong_AsLongLong(value.ptr());
  } else {
    PyObject* index = PyNumber_Index(value.ptr());
    if (index == nullptr) {
      PyErr_Clear();
      return std::nullopt;
    }
    result = PyLong_AsLongLong(index);
    Py_DECREF(index);
  }
  if (result == -1 && PyErr_Occurred()) {
    PyErr_Clear();
    return std::numeric_limits<long long>::max();
  }
  return result;
}

// An action: an integer in [0, 6).
int ParseAction(py::handle action) {
  const std::optional<long long> value = AsInteger(action);
  if (!value) {
    throw py::type_error("action: required an integer in [0, 6), got " + Repr(action) + " (" +
                         TypeName(action) + ")");
  }
  if (*value < 0 || *value >= kNumActions) {
    throw py::value_error("action: required an integer in [0, 6), got " + Repr(action));
  }
  return static_cast<int>(*value);
}

GameConfig MakeConfig(const std::string& game, double move_success_probability, double step_reward,
                      double delivery_reward, double illegal_reward, int time_limit) {
  GameConfig config;
  if (game == "classic") {
    config.game = Game::kClassic;
  } else if (game == "three") {
    config.game = Game::kThreePassengers;
  } else {
    throw py::value_error("game: required \"classic\" or \"three\", got \"" + game + "\"");
  }
  config.move_success_probability = move_success_probability;
  config.rewards = {step_reward, delivery_reward, illegal_reward};
  config.time_limit = time_limit;
  if (Status status = config.Validate(); !status.ok()) Throw(status);
  return config;
}

ObservationType ParseObservationType(const std::string& name) {
  if (name == "index") return ObservationType::kIndex;
  if (name == "onehot") return ObservationType::kOneHot;
  if (name == "features") return ObservationType::kFeatures;
  throw py::value_error("obs_type: required \"index\", \"onehot\" or \"features\", got \"" + name +
                        "\"");
}

// A read-only numpy view of `data` that keeps `owner` alive.
template <typename T>
py::array View(const T* data, std::vector<py::ssize_t> shape, py::handle owner,
               py::dtype dtype = py::dtype::of<T>()) {
  py::array array(dtype, std::move(shape), {}, data, owner);
  py::detail::array_proxy(array.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return array;
}

py::array_t<int8_t> MaskArray(ActionMask mask) {
  py::array_t<int8_t> array(kNumActions);
  int8_t* out = array.mutable_data();
  for (int a = 0; a < kNumActions; ++a) out[a] = mask.allows(a);
  return array;
}

// One game being played, with Gymnasium's reset/step contract. The Python class
// taxirl.TaxiEnv derives from it.
class Env {
 public:
  Env(const GameConfig& config, ObservationType type) : world_(config), type_(type) {}

  py::tuple Reset(py::handle seed, py::handle options) {
    CheckOpen("reset");
    const std::optional<uint64_t> parsed = ParseSeed(seed);
    if (parsed) {
      world_.Reset(*parsed);
    } else if (!started_) {
      world_.Reset(EntropySeed());  // as Gymnasium: never seeded means seeded from entropy
    } else {
      world_.Reset();
    }
    if (!options.is_none()) ApplyOptions(options);
    started_ = true;
    episode_over_ = false;
    frame_ = FrameInfo{};
    const int state = world_.state();
    return py::make_tuple(Observe(state), Info(1.0, ComputeActionMask(DecodeState(state))));
  }

  py::tuple Step(py::handle action_object) {
    CheckOpen("step");
    const int action = ParseAction(action_object);
    if (!started_) throw std::runtime_error("step: call reset() before the first step");
    if (episode_over_) {
      throw std::runtime_error(
          "step: the episode has ended (terminated or truncated); call "
          "reset() before stepping again");
    }
    const int from = world_.state();
    const StepResult step = world_.Step(action);
    episode_over_ = step.terminated || step.truncated;
    ++frame_.steps;
    frame_.last_action = action;
    frame_.last_reward = step.reward;
    frame_.total_return += step.reward;
    return py::make_tuple(Observe(step.state), step.reward, step.terminated, step.truncated,
                          Info(Probability(from, action, step), step.action_mask));
  }

  std::string Render() const {
    CheckOpen("render");
    if (!started_) throw std::runtime_error("render: call reset() first");
    return RenderFrame(world_.config().game, world_.state(), frame_, ColorMode::kPlain);
  }

  void Close() { closed_ = true; }
  bool closed() const { return closed_; }
  int state() const { return world_.state(); }
  int elapsed_steps() const { return world_.elapsed_steps(); }
  const GameConfig& config() const { return world_.config(); }

 private:
  void CheckOpen(const char* what) const {
    if (closed_) throw std::runtime_error(std::string(what) + ": the environment is closed");
  }

  // Taxi-v3's options are none; ours: {"state": s} starts the episode in state s.
  void ApplyOptions(py::handle options) {
    if (!py::isinstance<py::dict>(options)) {
      throw py::type_error("options: required None or a dict, got " + TypeName(options));
    }
    for (const auto& [key, value] : py::reinterpret_borrow<py::dict>(options)) {
      if (py::str(key).cast<std::string>() != "state") {
        throw py::value_error("options: required the key \"state\" only, got " + Repr(key));
      }
      const int num_states = world_.config().num_states();
      const std::optional<long long> state = AsInteger(value);
      if (!state || *state < 0 || *state >= num_states) {
        throw py::value_error("options[\"state\"]: required a state in [0, " +
                              std::to_string(num_states) + "), got " + Repr(value));
      }
      world_.SetState(static_cast<int>(*state));
    }
  }

  py::object Observe(int state) const {
    if (type_ == ObservationType::kIndex) return py::int_(state);
    py::array_t<int8_t> array(ObservationSize(world_.config().game, type_));
    std::memset(array.mutable_data(), 0, array.size());
    SparseObservation written;
    WriteDenseObservation(world_.config().game, type_, state, nullptr, array.mutable_data(),
                          &written);
    return array;
  }

  // The probability of the outcome that happened (Taxi-v3's info["prob"]).
  double Probability(int from, int action, const StepResult& step) const {
    OutcomeList outcomes;
    ListOutcomes(world_.config(), from, action, &outcomes);
    for (const Outcome& o : outcomes) {
      if (o.next_state == step.state && o.reward == step.reward && o.terminal == step.terminated) {
        return o.probability;
      }
    }
    return 0.0;  // unreachable: the simulator and the model never disagree
  }

  static py::dict Info(double probability, ActionMask mask) {
    py::dict info;
    info["prob"] = probability;
    info["action_mask"] = MaskArray(mask);
    return info;
  }

  TaxiWorld world_;
  ObservationType type_;
  bool started_ = false;
  bool episode_over_ = false;
  bool closed_ = false;
  FrameInfo frame_;
};

std::vector<py::ssize_t> DenseShape(const GameConfig& config, ObservationType type,
                                    py::ssize_t num_envs) {
  if (type == ObservationType::kIndex) return {0};
  return {num_envs, ObservationSize(config.game, type)};
}

void MakeReadOnly(py::array& array) {
  py::detail::array_proxy(array.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
}

AutoresetMode ParseAutoresetMode(const std::string& name) {
  if (name == "next_step") return AutoresetMode::kNextStep;
  if (name == "same_step") return AutoresetMode::kSameStep;
  throw py::value_error("autoreset_mode: required \"next_step\" or \"same_step\", got \"" + name +
                        "\"");
}

// VectorEnv writing into numpy arrays, made once. With copy=False every call returns these
// same read-only arrays, overwritten by the next call; they own their memory, so one kept
// after the environment is gone stays valid. In same-step mode info also holds
// "final_obs" (the last observations, valid where "_final_obs" is true).
class PyVectorEnv {
 public:
  PyVectorEnv(const GameConfig& config, ObservationType type, AutoresetMode mode, int num_envs,
              bool copy)
      : index_(num_envs),
        dense_(DenseShape(config, type, num_envs)),
        rewards_(num_envs),
        terminated_(num_envs),
        truncated_(num_envs),
        masks_(std::vector<py::ssize_t>{num_envs, kNumActions}),
        has_mask_(num_envs),
        final_index_(mode == AutoresetMode::kSameStep ? num_envs : 0),
        final_dense_(DenseShape(config, type, mode == AutoresetMode::kSameStep ? num_envs : 0)),
        has_final_(mode == AutoresetMode::kSameStep ? num_envs : 0),
        env_(config, type, mode, num_envs,
             {index_.mutable_data(), dense_.mutable_data(), rewards_.mutable_data(),
              reinterpret_cast<uint8_t*>(terminated_.mutable_data()),
              reinterpret_cast<uint8_t*>(truncated_.mutable_data()),
              reinterpret_cast<uint8_t*>(masks_.mutable_data()), final_index_.mutable_data(),
              final_dense_.mutable_data(), reinterpret_cast<uint8_t*>(has_final_.mutable_data())}),
        copy_(copy),
        same_step_(mode == AutoresetMode::kSameStep) {
    std::memset(dense_.mutable_data(), 0, dense_.nbytes());
    std::memset(final_dense_.mutable_data(), 0, final_dense_.nbytes());
    std::memset(final_index_.mutable_data(), 0, final_index_.nbytes());
    std::memset(has_final_.mutable_data(), 0, has_final_.nbytes());
    std::fill(has_mask_.mutable_data(), has_mask_.mutable_data() + num_envs, true);
    const bool index = type == ObservationType::kIndex;
    observations_ = index ? py::array(index_) : py::array(dense_);
    final_observations_ = index ? py::array(final_index_) : py::array(final_dense_);
    for (py::array* array : std::initializer_list<py::array*>{&observations_, &final_observations_,
                                                              &rewards_, &terminated_, &truncated_,
                                                              &masks_, &has_mask_, &has_final_}) {
      MakeReadOnly(*array);
    }
    info_["action_mask"] = masks_;
    info_["_action_mask"] = has_mask_;
    if (same_step_) {
      info_["final_obs"] = final_observations_;
      info_["_final_obs"] = has_final_;
    }
  }

  py::tuple Reset(py::handle seed, py::handle options) {
    CheckOpen("reset");
    if (!options.is_none()) {
      throw py::value_error("options: the vector environment takes none, got " + Repr(options));
    }
    const int n = env_.num_envs();
    if (!seed.is_none() && !PyIndex_Check(seed.ptr())) {
      // A sequence: one seed per environment.
      const py::sequence seeds = py::reinterpret_borrow<py::sequence>(seed);
      if (static_cast<int>(seeds.size()) != n) {
        throw py::value_error("seed: required an integer or " + std::to_string(n) + " seeds, got " +
                              std::to_string(seeds.size()));
      }
      std::vector<uint64_t> values(n);
      for (int i = 0; i < n; ++i) {
        const std::optional<uint64_t> s = ParseSeed(seeds[i]);
        values[i] = s ? *s : EntropySeed();
      }
      env_.Reset(values);
    } else if (const std::optional<uint64_t> s = ParseSeed(seed); s || !started_) {
      // Gymnasium: environment i gets seed + i.
      const uint64_t base = s ? *s : EntropySeed();
      std::vector<uint64_t> values(n);
      for (int i = 0; i < n; ++i) values[i] = base + static_cast<uint64_t>(i);
      env_.Reset(values);
    } else {
      env_.Reset();
    }
    started_ = true;
    if (!copy_) return py::make_tuple(observations_, info_);
    return py::make_tuple(Copy(observations_), CopyInfo());
  }

  py::tuple Step(py::handle actions_object) {
    CheckOpen("step");
    if (!started_) throw std::runtime_error("step: call reset() before the first step");
    const auto actions = IntegerArray<int64_t>("actions", actions_object,
                                               {static_cast<py::ssize_t>(env_.num_envs())});
    if (Status status = env_.Step(actions.data()); !status.ok()) Throw(status);
    if (!copy_) return py::make_tuple(observations_, rewards_, terminated_, truncated_, info_);
    return py::make_tuple(Copy(observations_), Copy(rewards_), Copy(terminated_), Copy(truncated_),
                          CopyInfo());
  }

  void Close() { closed_ = true; }
  bool closed() const { return closed_; }
  int num_envs() const { return env_.num_envs(); }
  bool copy() const { return copy_; }
  bool same_step() const { return same_step_; }
  const GameConfig& config() const { return env_.config(); }
  py::array_t<int64_t> states() const {
    py::array_t<int64_t> out(env_.num_envs());
    for (int i = 0; i < env_.num_envs(); ++i) out.mutable_data()[i] = env_.state(i);
    return out;
  }

 private:
  void CheckOpen(const char* what) const {
    if (closed_) throw std::runtime_error(std::string(what) + ": the environment is closed");
  }

  static py::array Copy(const py::array& view) {
    py::array copy(view.dtype(),
                   std::vector<py::ssize_t>(view.shape(), view.shape() + view.ndim()));
    std::memcpy(copy.mutable_data(), view.data(), view.nbytes());
    return copy;
  }

  py::dict CopyInfo() const {
    py::dict info;
    info["action_mask"] = Copy(masks_);
    info["_action_mask"] = has_mask_;  // all true, read-only: shared
    if (same_step_) {
      info["final_obs"] = Copy(final_observations_);
      info["_final_obs"] = Copy(has_final_);
    }
    return info;
  }

  // The buffers first: env_ writes into them.
  py::array_t<int64_t> index_;
  py::array_t<int8_t> dense_;
  py::array_t<double> rewards_;
  py::array_t<bool> terminated_;
  py::array_t<bool> truncated_;
  py::array_t<bool> masks_;
  py::array_t<bool> has_mask_;
  py::array_t<int64_t> final_index_;  // same-step mode only; empty otherwise
  py::array_t<int8_t> final_dense_;
  py::array_t<bool> has_final_;
  VectorEnv env_;
  bool copy_;
  bool same_step_;
  bool started_ = false;
  bool closed_ = false;
  py::array observations_;        // index_ or dense_
  py::array final_observations_;  // final_index_ or final_dense_
  py::dict info_;
};

// The full model of a game (common/game/tabular_model.h) as read-only numpy arrays.
struct Model {
  explicit Model(const GameConfig& config)
      : model(TabularModel::Build(config)), bellman(BellmanModel::Build(model)) {
    mask.resize(static_cast<size_t>(model.num_states) * kNumActions);
    for (int s = 0; s < model.num_states; ++s) {
      for (int a = 0; a < kNumActions; ++a)
        mask[s * kNumActions + a] = model.action_mask[s].allows(a);
    }
  }
  TabularModel model;
  BellmanModel bellman;
  std::vector<uint8_t> mask;
};

py::dict SolverReport(const std::vector<double>& values, const std::vector<int>& policy,
                      int iterations, double residual, double seconds) {
  py::dict report;
  report["values"] = py::array_t<double>(values.size(), values.data());
  py::array_t<int64_t> actions(policy.size());
  for (size_t s = 0; s < policy.size(); ++s) actions.mutable_data()[s] = policy[s];
  report["policy"] = actions;
  report["iterations"] = iterations;
  report["bellman_residual"] = residual;
  report["seconds"] = seconds;
  return report;
}

py::dict ScoreReport(const PolicyScore& score) {
  py::dict report;
  report["score"] = score.score;
  report["optimal_score"] = score.optimal_score;
  report["gap"] = score.gap;
  report["optimal_action_share"] = score.optimal_action_share;
  report["solved"] = score.solved;
  return report;
}

// ExactScorer with its inputs checked (it aborts on what it is not meant to receive).
class Scorer {
 public:
  // `config` valid (a GameConfig is validated when made); gamma in (0, 1), checked by Make().
  Scorer(const GameConfig& config, double gamma) : scorer_(config, gamma) {}

  static std::shared_ptr<Scorer> Make(const GameConfig& config, double gamma) {
    if (!(gamma > 0.0 && gamma < 1.0)) {
      throw py::value_error("gamma: required a discount in (0, 1), got " + std::to_string(gamma));
    }
    return std::make_shared<Scorer>(config, gamma);
  }

  py::dict ScoreDeterministic(py::handle policy) const {
    const int n = scorer_.model().num_states;
    const auto actions = IntegerArray<int64_t>("policy", policy, {n});
    std::vector<int> converted(n);
    for (int s = 0; s < n; ++s) {
      const int64_t a = actions.data()[s];
      if (a < 0 || a >= kNumActions) {
        throw py::value_error("policy[" + std::to_string(s) +
                              "]: required an action in [0, 6), got " + std::to_string(a));
      }
      converted[s] = static_cast<int>(a);
    }
    return ScoreReport(scorer_.ScoreDeterministic(converted));
  }

  py::dict ScoreStochastic(py::handle policy) const {
    const int n = scorer_.model().num_states;
    const py::array array = AsArray(policy);
    if (array.dtype().kind() != 'f') {
      throw py::type_error("policy: required a float array of action probabilities, got dtype " +
                           DtypeText(array));
    }
    if (array.ndim() != 2 || array.shape(0) != n || array.shape(1) != kNumActions) {
      throw py::value_error("policy: required shape (" + std::to_string(n) + ", 6), got " +
                            ShapeText(array));
    }
    const auto probabilities =
        py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(array);
    const double* p = probabilities.data();
    for (int s = 0; s < n; ++s) {
      double sum = 0.0;
      for (int a = 0; a < kNumActions; ++a) {
        const double q = p[s * kNumActions + a];
        if (!(q >= 0.0 && std::isfinite(q))) {
          throw py::value_error("policy[" + std::to_string(s) + ", " + std::to_string(a) +
                                "]: required a probability >= 0, got " + std::to_string(q));
        }
        sum += q;
      }
      if (std::abs(sum - 1.0) > 1e-6) {
        throw py::value_error("policy[" + std::to_string(s) +
                              "]: required probabilities summing to 1, got a sum of " +
                              std::to_string(sum));
      }
    }
    return ScoreReport(
        scorer_.ScoreStochastic(std::span<const double>(p, static_cast<size_t>(n) * kNumActions)));
  }

  const ExactScorer& scorer() const { return scorer_; }

 private:
  ExactScorer scorer_;
};

// taxirl.GameConfig: a game and its settings.
void BindGameConfig(py::module_& m) {
  py::class_<GameConfig>(m, "GameConfig", "A game and its settings (SPEC 1-2), validated.")
      .def(py::init(&MakeConfig), py::arg("game"), py::arg("move_success_probability"),
           py::arg("step_reward"), py::arg("delivery_reward"), py::arg("illegal_reward"),
           py::arg("time_limit"))
      .def_property_readonly("game",
                             [](const GameConfig& c) { return std::string(GameName(c.game)); })
      .def_property_readonly("move_success_probability",
                             [](const GameConfig& c) { return c.move_success_probability; })
      .def_property_readonly("step_reward", [](const GameConfig& c) { return c.rewards.step; })
      .def_property_readonly("delivery_reward",
                             [](const GameConfig& c) { return c.rewards.delivery; })
      .def_property_readonly("illegal_reward",
                             [](const GameConfig& c) { return c.rewards.illegal; })
      .def_property_readonly("time_limit", [](const GameConfig& c) { return c.time_limit; })
      .def_property_readonly("num_states", &GameConfig::num_states)
      .def("describe", &GameConfig::Describe)
      .def("__repr__", [](const GameConfig& c) { return "GameConfig(" + c.Describe() + ")"; });
}

// taxirl.Env: one game, Gymnasium's contract.
void BindEnv(py::module_& m) {
  py::class_<Env>(m, "Env", "One game with Gymnasium's reset/step contract.")
      .def(py::init([](const GameConfig& config, const std::string& obs_type) {
             return Env(config, ParseObservationType(obs_type));
           }),
           py::arg("config"), py::arg("obs_type") = "index")
      .def("reset", &Env::Reset, py::arg("seed") = py::none(), py::arg("options") = py::none(),
           "reset(seed=None, options=None) -> (obs, info): a new episode; a seed reseeds, none "
           "continues the stream (the first from entropy). options={'state': s} starts in s.")
      .def("step", &Env::Step, py::arg("action"),
           "step(action) -> (obs, reward, terminated, truncated, info), info = {'prob': p, "
           "'action_mask': int8[6]}. ValueError for an action outside [0, 6), TypeError for a "
           "non-integer, RuntimeError after the episode's end or close().")
      .def("render", &Env::Render, "The terminal renderer's plain frame (common/game/render.h).")
      .def("close", &Env::Close, "Ends the environment; later calls raise RuntimeError.")
      .def_property_readonly("closed", &Env::closed)
      .def_property_readonly("state", &Env::state)
      .def_property_readonly("elapsed_steps", &Env::elapsed_steps)
      .def_property_readonly("config", &Env::config);
}

// taxirl.VectorEnv: N games stepped per call.
void BindVectorEnv(py::module_& m) {
  py::class_<PyVectorEnv>(m, "VectorEnv", "N games stepped in C++ per call, with auto-reset.")
      .def(py::init([](const GameConfig& config, int num_envs, const std::string& obs_type,
                       const std::string& autoreset_mode, bool copy) {
             if (num_envs < 1) {
               throw py::value_error("num_envs: required at least 1, got " +
                                     std::to_string(num_envs));
             }
             return std::make_unique<PyVectorEnv>(config, ParseObservationType(obs_type),
                                                  ParseAutoresetMode(autoreset_mode), num_envs,
                                                  copy);
           }),
           py::arg("config"), py::arg("num_envs"), py::arg("obs_type") = "index",
           py::arg("autoreset_mode") = "next_step", py::arg("copy") = true)
      .def("reset", &PyVectorEnv::Reset, py::arg("seed") = py::none(),
           py::arg("options") = py::none(),
           "reset(seed=None, options=None) -> (obs, info): every environment; seed s gives "
           "environment i the seed s + i, a list one seed each, None continues the streams.")
      .def("step", &PyVectorEnv::Step, py::arg("actions"),
           "step(actions) -> (obs, rewards, terminated, truncated, info): actions an integer "
           "array (num_envs,); info['action_mask'] bool (num_envs, 6).")
      .def("close", &PyVectorEnv::Close, "Ends the environment; later calls raise RuntimeError.")
      .def_property_readonly("closed", &PyVectorEnv::closed)
      .def_property_readonly("num_envs", &PyVectorEnv::num_envs)
      .def_property_readonly("copy", &PyVectorEnv::copy)
      .def_property_readonly(
          "autoreset_mode",
          [](const PyVectorEnv& env) { return env.same_step() ? "same_step" : "next_step"; })
      .def_property_readonly("config", &PyVectorEnv::config)
      .def_property_readonly("states", &PyVectorEnv::states);
}

// taxirl.Model: the full model as read-only arrays that keep the model alive.
void BindModel(py::module_& m) {
  py::class_<Model, std::shared_ptr<Model>>(
      m, "Model", "The full model of a game as read-only numpy arrays (CSR).")
      .def(py::init<const GameConfig&>(), py::arg("config"))
      .def_property_readonly("config", [](const Model& self) { return self.model.config; })
      .def_property_readonly("num_states", [](const Model& self) { return self.model.num_states; })
      .def_property_readonly("num_actions", [](const Model&) { return kNumActions; })
      .def_property_readonly(
          "offsets",
          [](py::object self) {
            const Model& model = self.cast<const Model&>();
            return View(model.model.first_outcome.data(),
                        {static_cast<py::ssize_t>(model.model.first_outcome.size())}, self);
          })
      .def_property_readonly("probabilities",
                             [](py::object self) {
                               const Model& model = self.cast<const Model&>();
                               return View(model.model.probability.data(),
                                           {model.model.num_outcomes()}, self);
                             })
      .def_property_readonly("next_states",
                             [](py::object self) {
                               const Model& model = self.cast<const Model&>();
                               return View(model.model.next_state.data(),
                                           {model.model.num_outcomes()}, self);
                             })
      .def_property_readonly("rewards",
                             [](py::object self) {
                               const Model& model = self.cast<const Model&>();
                               return View(model.model.reward.data(), {model.model.num_outcomes()},
                                           self);
                             })
      .def_property_readonly("terminals",
                             [](py::object self) {
                               const Model& model = self.cast<const Model&>();
                               return View(model.model.terminal.data(),
                                           {model.model.num_outcomes()}, self, py::dtype("bool"));
                             })
      .def_property_readonly("start_probabilities",
                             [](py::object self) {
                               const Model& model = self.cast<const Model&>();
                               return View(model.model.start_probability.data(),
                                           {model.model.num_states}, self);
                             })
      .def_property_readonly("action_masks", [](py::object self) {
        const Model& model = self.cast<const Model&>();
        return View(model.mask.data(), {model.model.num_states, kNumActions}, self,
                    py::dtype("bool"));
      });
}

// value_iteration and policy_iteration on a Model.
void BindSolvers(py::module_& m) {
  m.def(
      "value_iteration",
      [](const Model& model, double gamma, double tolerance, int max_iterations) {
        ValueIterationOptions options;
        options.gamma = gamma;
        options.tolerance = tolerance;
        options.max_iterations = max_iterations;
        if (Status s = options.Validate(); !s.ok()) Throw(s);
        const ValueIterationResult r = Unwrap(RunValueIteration(model.bellman, options));
        return SolverReport(r.values, r.policy, r.iterations, r.bellman_residual, r.seconds);
      },
      py::arg("model"), py::arg("gamma"), py::arg("tolerance"), py::arg("max_iterations"));

  m.def(
      "policy_iteration",
      [](const Model& model, double gamma, const std::string& evaluation, double tolerance,
         int max_iterations, int max_evaluation_sweeps) {
        PolicyIterationOptions options;
        options.gamma = gamma;
        if (evaluation == "exact") {
          options.evaluation = PolicyEvaluationMethod::kExact;
        } else if (evaluation == "iterative") {
          options.evaluation = PolicyEvaluationMethod::kIterative;
        } else {
          throw py::value_error("evaluation: required \"exact\" or \"iterative\", got \"" +
                                evaluation + "\"");
        }
        options.tolerance = tolerance;
        options.max_iterations = max_iterations;
        options.max_evaluation_sweeps = max_evaluation_sweeps;
        if (Status s = options.Validate(); !s.ok()) Throw(s);
        const PolicyIterationResult r = Unwrap(RunPolicyIteration(model.bellman, options));
        py::dict report =
            SolverReport(r.values, r.policy, r.iterations, r.bellman_residual, r.seconds);
        report["evaluation_sweeps"] = r.evaluation_sweeps;
        return report;
      },
      py::arg("model"), py::arg("gamma"), py::arg("evaluation"), py::arg("tolerance"),
      py::arg("max_iterations"), py::arg("max_evaluation_sweeps"));
}

// taxirl.Scorer: the exact scorer.
void BindScorer(py::module_& m) {
  py::class_<Scorer, std::shared_ptr<Scorer>>(m, "Scorer",
                                              "The exact scorer of SPEC 4 for one game and gamma.")
      .def(py::init(&Scorer::Make), py::arg("config"), py::arg("gamma"))
      .def("score_deterministic", &Scorer::ScoreDeterministic, py::arg("policy"))
      .def("score_stochastic", &Scorer::ScoreStochastic, py::arg("policy"))
      .def_property_readonly("optimal_score",
                             [](const Scorer& s) { return s.scorer().optimal_score(); })
      .def_property_readonly("num_states",
                             [](const Scorer& s) { return s.scorer().model().num_states; })
      .def_property_readonly(
          "optimal_q",
          [](const Scorer& s) {
            const std::vector<double>& q = s.scorer().optimal_q();
            py::array_t<double> out(
                {static_cast<py::ssize_t>(q.size() / kNumActions), py::ssize_t{kNumActions}});
            std::memcpy(out.mutable_data(), q.data(), q.size() * sizeof(double));
            return out;
          })
      .def_property_readonly("reachable_states", [](const Scorer& s) {
        const std::vector<int>& r = s.scorer().reachable_states();
        py::array_t<int64_t> out(r.size());
        for (size_t i = 0; i < r.size(); ++i) out.mutable_data()[i] = r[i];
        return out;
      });
}

}  // namespace
}  // namespace taxirl::python

PYBIND11_MODULE(_taxirl, m) {
  using namespace taxirl;
  using namespace taxirl::python;
  m.doc() =
      "The taxirl engine (C++). Use the taxirl package: taxirl.make, taxirl.vector, taxirl.score.";
  m.attr("NUM_ACTIONS") = kNumActions;
  m.attr("SOLVED_GAP") = kSolvedGap;
  // GameConfig first: the others' signatures name it.
  BindGameConfig(m);
  BindEnv(m);
  BindVectorEnv(m);
  BindModel(m);
  BindSolvers(m);
  BindScorer(m);
}
