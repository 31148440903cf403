"""The model of a game, the tabular solvers on it, and the exact score of a policy (SPEC 4)."""
from __future__ import annotations

import functools
from typing import Any, Dict, Optional

import numpy as np

from . import _taxirl
from ._config import Rainy, config_key, make_config

__all__ = ["Model", "model", "value_iteration", "policy_iteration", "score", "optimal_q"]

Model = _taxirl.Model


def model(game: str, rainy: Rainy = None, step_reward: float = -1.0, delivery_reward: float = 20.0,
          illegal_reward: float = -10.0, time_limit: int = 200) -> Model:
    """The full model of a game (the same as ``make(game, ...).model()``).

    Read-only numpy arrays, CSR layout: the outcomes of (state s, action a) are the indices
    ``offsets[s*6 + a] : offsets[s*6 + a + 1]`` of ``probabilities``, ``next_states``,
    ``rewards`` and ``terminals``; also ``start_probabilities`` (per state) and
    ``action_masks`` (bool, num_states x 6).
    """
    return Model(make_config(game, rainy, step_reward, delivery_reward, illegal_reward, time_limit))


def _as_model(value: Any) -> Model:
    if isinstance(value, Model):
        return value
    if hasattr(value, "model") and callable(value.model):
        return value.model()
    raise TypeError(f"model: required a taxirl.Model (env.model() or taxirl.model(...)), got "
                    f"{type(value).__name__}")


def value_iteration(model: Any, gamma: float = 0.99, tolerance: float = 1e-10,
                    max_iterations: int = 100_000) -> Dict[str, Any]:
    """Value iteration (SPEC 5) by the C++ solver (learner/tabular/value_iteration.h).

    ``model``: a Model or an environment. Returns ``values`` (float64, num_states),
    ``policy`` (int64, greedy, ties to the lowest action), ``iterations``,
    ``bellman_residual`` and ``seconds``. ValueError for a bad option; RuntimeError when
    the sweeps do not converge.
    """
    return _taxirl.value_iteration(_as_model(model), float(gamma), float(tolerance),
                                   int(max_iterations))


def policy_iteration(model: Any, gamma: float = 0.99, evaluation: str = "exact",
                     tolerance: float = 1e-10, max_iterations: int = 1000,
                     max_evaluation_sweeps: int = 1_000_000) -> Dict[str, Any]:
    """Policy iteration (SPEC 5) by the C++ solver (learner/tabular/policy_iteration.h).

    evaluation: "exact" (a sparse linear solve) or "iterative" (sweeps to the tolerance).
    Returns value_iteration()'s keys and ``evaluation_sweeps``.
    """
    return _taxirl.policy_iteration(_as_model(model), float(gamma), evaluation, float(tolerance),
                                    int(max_iterations), int(max_evaluation_sweeps))


@functools.lru_cache(maxsize=16)
def _scorer(key: tuple, gamma: float) -> _taxirl.Scorer:
    game, p, step, delivery, illegal, limit = key
    return _taxirl.Scorer(_taxirl.GameConfig(game, p, step, delivery, illegal, limit), gamma)


def _game_of(policy: np.ndarray) -> str:
    states = policy.shape[0] if policy.ndim >= 1 else -1
    if states == 500:
        return "classic"
    if states == 1500:
        return "three"
    raise ValueError("policy: required shape (500,) or (1500,) (one action per state) or "
                     f"(500, 6) or (1500, 6) (action probabilities), got {policy.shape}")


def score(policy: Any, game: Optional[str] = None, rainy: Rainy = None, step_reward: float = -1.0,
          delivery_reward: float = 20.0, illegal_reward: float = -10.0, time_limit: int = 200,
          gamma: float = 0.99) -> Dict[str, Any]:
    """The exact score of a policy (SPEC 4), the numbers of ``taxi eval`` (learner/tabular/exact_score.h).

    policy: one action per state (an integer array of num_states), or action probabilities
      (a float array num_states x 6, rows summing to 1). A Q-table scores as
      ``score(q.argmax(axis=1))``.
    game: "classic" or "three"; None infers it from the number of states (500 or 1500).
    gamma: the discount of Q*, which decides which actions are optimal.
    Returns the keys of the JSON report: ``game``, ``gamma``, ``score``, ``optimal_score``,
    ``gap``, ``optimal_action_share``, ``solved`` (gap < 0.01).
    SPEC N is section N of docs/SPEC.md, the project's specification.
    """
    array = np.asarray(policy)
    if game is None:
        game = _game_of(array)
    config = make_config(game, rainy, step_reward, delivery_reward, illegal_reward, time_limit)
    if not (0.0 < float(gamma) < 1.0):
        raise ValueError(f"gamma: required a discount in (0, 1), got {gamma}")
    scorer = _scorer(config_key(config), float(gamma))
    if array.ndim == 1:
        report = scorer.score_deterministic(array)
    elif array.ndim == 2:
        report = scorer.score_stochastic(array)
    else:
        n = config.num_states
        raise ValueError(f"policy: required shape ({n},) (one action per state) or ({n}, 6) "
                         f"(action probabilities), got {array.shape}")
    return {"game": config.game, "gamma": float(gamma), **report}


def optimal_q(game: str, rainy: Rainy = None, step_reward: float = -1.0,
              delivery_reward: float = 20.0, illegal_reward: float = -10.0,
              time_limit: int = 200, gamma: float = 0.99) -> np.ndarray:
    """Q*(s, a) of a game (float64, num_states x 6), as the scorer computes it."""
    config = make_config(game, rainy, step_reward, delivery_reward, illegal_reward, time_limit)
    if not (0.0 < float(gamma) < 1.0):
        raise ValueError(f"gamma: required a discount in (0, 1), got {gamma}")
    return _scorer(config_key(config), float(gamma)).optimal_q
