"""TaxiEnv: one Taxi World game with Gymnasium's Env API, stepped by the C++ engine."""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple


from . import _taxirl
from ._config import Rainy, make_config
from .spaces import Discrete, MultiBinary

__all__ = ["TaxiEnv", "make"]

OBS_TYPES = ("index", "onehot", "features")
RENDER_MODES = (None, "ansi", "human")


def observation_space(config: _taxirl.GameConfig, obs_type: str):
    """Discrete(num_states) for the index; MultiBinary(width) for the SPEC 3 encodings."""
    if obs_type == "index":
        return Discrete(config.num_states)
    if obs_type == "onehot":
        return MultiBinary(config.num_states)
    return MultiBinary(22 if config.game == "three" else 19)


class TaxiEnv(_taxirl.Env):
    """One game with Gymnasium's API: ``reset(seed=None, options=None) -> (obs, info)``,
    ``step(action) -> (obs, reward, terminated, truncated, info)``, ``render()``, ``close()``.

    ``info`` holds ``"prob"`` (the probability of the outcome that happened) and
    ``"action_mask"`` (an int8 array of 6, SPEC 1), as Gymnasium's Taxi. The first
    ``reset()`` without a seed seeds from entropy; later ones continue the stream. An
    episode is truncated after ``time_limit`` steps; stepping after the end, before
    ``reset()``, or after ``close()`` raises RuntimeError; a bad action raises ValueError
    (out of [0, 6)) or TypeError (not an integer). ``reset(options={"state": s})`` starts
    in state ``s``. ``step`` is the engine's own (no Python frame in between, for speed).
    """

    metadata = {"render_modes": ["ansi", "human"], "render_fps": 4}
    spec = None

    def __init__(self, config: _taxirl.GameConfig, obs_type: str = "index",
                 render_mode: Optional[str] = None):
        if obs_type not in OBS_TYPES:
            raise ValueError(f'obs_type: required "index", "onehot" or "features", got {obs_type!r}')
        if render_mode not in RENDER_MODES:
            raise ValueError(f'render_mode: required None, "ansi" or "human", got {render_mode!r}')
        super().__init__(config, obs_type)
        self.obs_type = obs_type
        self.render_mode = render_mode
        self.observation_space = observation_space(config, obs_type)
        self.action_space = Discrete(_taxirl.NUM_ACTIONS)
        self.reward_range = (-float("inf"), float("inf"))
        self._model: Optional[_taxirl.Model] = None
        self._transitions: Optional[Dict[int, Dict[int, List[Tuple[float, int, float, bool]]]]] = None

    def reset(self, *, seed: Optional[int] = None,
              options: Optional[Dict[str, Any]] = None) -> Tuple[Any, Dict[str, Any]]:
        result = super().reset(seed, options)
        if self.render_mode == "human":
            print(super().render())
        return result

    def render(self) -> Optional[str]:
        """The frame of the terminal renderer (common/game/render.h), plain text; printed and None
        in "human" mode."""
        frame = super().render()
        if self.render_mode == "human":
            print(frame)
            return None
        return frame

    def model(self) -> _taxirl.Model:
        """The full transition model of this game (``taxirl.Model``: CSR numpy arrays)."""
        if self._model is None:
            self._model = _taxirl.Model(self.config)
        return self._model

    @property
    def P(self) -> Dict[int, Dict[int, List[Tuple[float, int, float, bool]]]]:
        """Gymnasium's Taxi table: ``P[s][a] = [(probability, next_state, reward, terminated)]``."""
        if self._transitions is None:
            model = self.model()
            offsets = model.offsets.tolist()
            p, nxt = model.probabilities.tolist(), model.next_states.tolist()
            r, t = model.rewards.tolist(), model.terminals.tolist()
            self._transitions = {
                s: {a: [(p[i], nxt[i], r[i], t[i])
                        for i in range(offsets[s * 6 + a], offsets[s * 6 + a + 1])]
                    for a in range(6)}
                for s in range(model.num_states)}
        return self._transitions

    @property
    def unwrapped(self) -> "TaxiEnv":
        return self

    def __enter__(self) -> "TaxiEnv":
        return self

    def __exit__(self, *args: Any) -> bool:
        self.close()
        return False

    def __repr__(self) -> str:
        return f"<TaxiEnv {self.config.describe()}, obs_type={self.obs_type}>"


def make(game: str, rainy: Rainy = None, step_reward: float = -1.0, delivery_reward: float = 20.0,
         illegal_reward: float = -10.0, time_limit: int = 200, obs_type: str = "index",
         render_mode: Optional[str] = None) -> TaxiEnv:
    """A Taxi World game with Gymnasium's API.

    game: "classic" (Gymnasium's Taxi-v3, 500 states; "Taxi-v3" is accepted as a name for
      it) or "three" (the three-passenger game, 1500 states).
    rainy: None or False for dry roads; True for Gymnasium's rainy roads (a move goes the
      intended way with probability 0.8); a number p for that probability.
    step_reward, delivery_reward, illegal_reward: the reward settings (SPEC 2).
    time_limit: steps after which an episode is truncated.
    obs_type: "index" (an int, the default), "onehot" or "features" (int8 0/1 arrays, SPEC 3).
    render_mode: None or "ansi" (render() returns the text) or "human" (printed).
    Raises ValueError for a bad option, with the library's message.
    SPEC N is section N of docs/SPEC.md, the project's specification.
    """
    return TaxiEnv(make_config(game, rainy, step_reward, delivery_reward, illegal_reward,
                               time_limit), obs_type, render_mode)
