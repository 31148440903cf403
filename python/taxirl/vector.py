"""VectorEnv: N Taxi World games stepped in C++ per call, Gymnasium's vector API."""
from __future__ import annotations

from typing import Any, Dict, Optional, Sequence, Tuple, Union

import numpy as np

from . import _taxirl
from ._config import Rainy, make_config
from .env import OBS_TYPES, observation_space
from .spaces import Discrete, MultiBinary, MultiDiscrete

__all__ = ["VectorEnv", "vector"]

AUTORESET_MODES = {"next_step": "NextStep", "same_step": "SameStep"}


class VectorEnv(_taxirl.VectorEnv):
    """N games with Gymnasium 1.x's vector API and one of its two auto-reset modes:

    - ``autoreset_mode="next_step"`` (Gymnasium's default, and ours): the step that ends an
      episode returns its last observation with ``terminated`` or ``truncated`` set; the
      next ``step()`` ignores that environment's action, resets it and returns the new
      episode's first observation, reward 0, both flags false.
    - ``autoreset_mode="same_step"``: the step that ends an episode returns its reward and
      flags with the next episode's first observation; the last one is in
      ``info["final_obs"]`` (an array of the observations' dtype, rows valid where
      ``info["_final_obs"]`` is true; Gymnasium holds them in an object array).

    ``reset(seed=s)`` seeds environment i with ``s + i`` (as Gymnasium), so environment i
    plays exactly as ``make(...)`` reset with seed ``s + i``; a list gives one seed each.
    ``step(actions)`` takes an integer array of shape ``(num_envs,)`` (int64 is used without
    a copy) and returns ``(obs, rewards, terminated, truncated, info)``: obs int64
    ``(num_envs,)`` (index) or int8 ``(num_envs, width)``, rewards float64, the flags bool;
    ``info["action_mask"]`` is a bool array ``(num_envs, 6)`` (and ``info["_action_mask"]``
    all true, Gymnasium's habit). With ``copy=False`` the arrays are read-only views of the
    engine's buffers, the same objects every call, overwritten by the next call: copy what
    you keep. With ``copy=True`` (the default, as Gymnasium's) each call returns new arrays.
    """

    def __init__(self, config: _taxirl.GameConfig, num_envs: int, seed: Optional[int] = None,
                 obs_type: str = "index", copy: bool = True, autoreset_mode: str = "next_step"):
        if obs_type not in OBS_TYPES:
            raise ValueError(f'obs_type: required "index", "onehot" or "features", got {obs_type!r}')
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs: required an integer, got {num_envs!r}")
        if autoreset_mode not in AUTORESET_MODES:
            raise ValueError('autoreset_mode: required "next_step" or "same_step", got '
                             f"{autoreset_mode!r}")
        super().__init__(config, int(num_envs), obs_type, autoreset_mode, bool(copy))
        # Gymnasium's names of the modes (gymnasium.vector.AutoresetMode values).
        self.metadata = {"autoreset_mode": AUTORESET_MODES[autoreset_mode]}
        self.obs_type = obs_type
        self._initial_seed = seed
        self._reset_done = False
        self.single_observation_space = observation_space(config, obs_type)
        self.single_action_space = Discrete(_taxirl.NUM_ACTIONS)
        if obs_type == "index":
            self.observation_space = MultiDiscrete([config.num_states] * self.num_envs)
        else:
            self.observation_space = MultiBinary((self.num_envs,) + self.single_observation_space.shape)
        self.action_space = MultiDiscrete([_taxirl.NUM_ACTIONS] * self.num_envs)

    def reset(self, *, seed: Union[None, int, Sequence[Optional[int]]] = None,
              options: Optional[Dict[str, Any]] = None) -> Tuple[np.ndarray, Dict[str, Any]]:
        """Resets every environment; the first reset without a seed uses vector()'s seed."""
        if seed is None and not self._reset_done:
            seed = self._initial_seed
        result = super().reset(seed, options)
        self._reset_done = True
        return result

    @property
    def unwrapped(self) -> "VectorEnv":
        return self

    def __enter__(self) -> "VectorEnv":
        return self

    def __exit__(self, *args: Any) -> bool:
        self.close()
        return False

    def __repr__(self) -> str:
        return f"<VectorEnv {self.num_envs} x {self.config.describe()}, obs_type={self.obs_type}>"


def vector(game: str, num_envs: int, seed: Optional[int] = None, rainy: Rainy = None,
           step_reward: float = -1.0, delivery_reward: float = 20.0,
           illegal_reward: float = -10.0, time_limit: int = 200, obs_type: str = "index",
           copy: bool = True, autoreset_mode: str = "next_step") -> VectorEnv:
    """``num_envs`` games of ``make(game, ...)``, stepped together in C++ (see VectorEnv).

    seed: the seed of the first ``reset()`` when it is given none (environment i gets
      seed + i); None seeds from entropy. The game options are make()'s.
    copy: False returns the engine's buffers as read-only views, without any copy.
    autoreset_mode: "next_step" (Gymnasium's default) or "same_step".
    """
    config = make_config(game, rainy, step_reward, delivery_reward, illegal_reward, time_limit)
    return VectorEnv(config, num_envs, seed, obs_type, copy, autoreset_mode)
