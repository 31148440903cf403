"""The game options every entry point takes, turned into the engine's GameConfig."""
from __future__ import annotations

import numbers
from typing import Union

from . import _taxirl

# Gymnasium's is_rainy probability (SPEC 2): rainy=True means this.
DEFAULT_RAINY_PROBABILITY = 0.8
GAME_ALIASES = {"classic": "classic", "three": "three", "Taxi-v3": "classic"}

Rainy = Union[None, bool, float]


def move_success_probability(rainy: Rainy) -> float:
    """None or False: dry roads (1.0); True: 0.8; a number p: p."""
    if rainy is None or rainy is False:
        return 1.0
    if rainy is True:
        return DEFAULT_RAINY_PROBABILITY
    if isinstance(rainy, numbers.Real):
        return float(rainy)
    raise TypeError(f"rainy: required None, a bool or a probability, got {rainy!r}")


def make_config(game: str, rainy: Rainy = None, step_reward: float = -1.0,
                delivery_reward: float = 20.0, illegal_reward: float = -10.0,
                time_limit: int = 200) -> _taxirl.GameConfig:
    """Validates the options (ValueError with the library's message) into a GameConfig."""
    if not isinstance(game, str) or game not in GAME_ALIASES:
        raise ValueError(f'game: required "classic" or "three", got {game!r}')
    if isinstance(time_limit, bool) or not isinstance(time_limit, numbers.Integral):
        raise TypeError(f"time_limit: required an integer, got {time_limit!r}")
    if not -2**31 <= time_limit < 2**31:
        raise ValueError(f"time limit: required at least 1 step, got {time_limit}")
    for name, value in (("step_reward", step_reward), ("delivery_reward", delivery_reward),
                        ("illegal_reward", illegal_reward)):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise TypeError(f"{name}: required a number, got {value!r}")
    return _taxirl.GameConfig(GAME_ALIASES[game], move_success_probability(rainy),
                              float(step_reward), float(delivery_reward), float(illegal_reward),
                              int(time_limit))


def config_key(config: _taxirl.GameConfig) -> tuple:
    return (config.game, config.move_success_probability, config.step_reward,
            config.delivery_reward, config.illegal_reward, config.time_limit)
