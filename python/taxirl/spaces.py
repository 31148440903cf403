"""Small stand-ins for Gymnasium's spaces (Discrete, MultiBinary, MultiDiscrete).

They have what programs written for Gymnasium use: ``n``/``nvec``, ``shape``, ``dtype``,
``seed()``, ``sample()`` (with an action mask for Discrete), ``contains()`` and ``in``.
Gymnasium itself is not a dependency.
"""
from __future__ import annotations

from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np

__all__ = ["Space", "Discrete", "MultiBinary", "MultiDiscrete"]


class Space:
    """What every space has: a shape, a dtype and its own random generator."""

    def __init__(self, shape: Tuple[int, ...], dtype: Any, seed: Optional[int] = None):
        self.shape: Tuple[int, ...] = tuple(shape)
        self.dtype = np.dtype(dtype)
        self._np_random: Optional[np.random.Generator] = None
        if seed is not None:
            self.seed(seed)

    @property
    def np_random(self) -> np.random.Generator:
        """The generator ``sample()`` draws from; seeded from entropy unless ``seed()`` was called."""
        if self._np_random is None:
            self.seed()
        return self._np_random  # type: ignore[return-value]

    def seed(self, seed: Optional[int] = None) -> list:
        """Reseeds ``sample()``; returns ``[seed]`` as Gymnasium does."""
        self._np_random = np.random.default_rng(seed)
        return [seed]

    def contains(self, x: Any) -> bool:
        raise NotImplementedError

    def __contains__(self, x: Any) -> bool:
        return self.contains(x)

    def sample(self, mask: Any = None) -> Any:
        raise NotImplementedError


class Discrete(Space):
    """The integers ``start, ..., start + n - 1`` (dtype int64), as ``gymnasium.spaces.Discrete``."""

    def __init__(self, n: int, seed: Optional[int] = None, start: int = 0):
        if int(n) <= 0:
            raise ValueError(f"n: required a positive number of values, got {n}")
        self.n = int(n)
        self.start = int(start)
        super().__init__((), np.int64, seed)

    def sample(self, mask: Any = None) -> np.int64:
        """A uniform value; with ``mask`` (int8 array of n 0/1 entries), a uniform allowed one.

        As Gymnasium's: when the mask allows nothing, ``start`` is returned.
        """
        if mask is None:
            return np.int64(self.start + self.np_random.integers(self.n))
        mask = np.asarray(mask)
        if mask.shape != (self.n,):
            raise ValueError(f"mask: required shape ({self.n},), got {mask.shape}")
        if mask.dtype != np.int8 and mask.dtype != np.bool_:
            raise TypeError(f"mask: required dtype int8 (or bool), got {mask.dtype}")
        allowed = np.flatnonzero(mask)
        if allowed.size == 0:
            return np.int64(self.start)
        return np.int64(self.start + allowed[self.np_random.integers(allowed.size)])

    def contains(self, x: Any) -> bool:
        if isinstance(x, (bool, np.bool_)):
            return False
        if isinstance(x, (int, np.integer)):
            value = int(x)
        elif isinstance(x, np.ndarray) and x.shape == () and np.issubdtype(x.dtype, np.integer):
            value = int(x)
        else:
            return False
        return self.start <= value < self.start + self.n

    def __repr__(self) -> str:
        return f"Discrete({self.n})" if self.start == 0 else f"Discrete({self.n}, start={self.start})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Discrete) and (self.n, self.start) == (other.n, other.start)


class MultiBinary(Space):
    """0/1 arrays of a fixed shape (dtype int8), as ``gymnasium.spaces.MultiBinary``."""

    def __init__(self, n: Union[int, Sequence[int]], seed: Optional[int] = None):
        shape = (int(n),) if np.isscalar(n) else tuple(int(k) for k in n)  # type: ignore[arg-type]
        if any(k <= 0 for k in shape):
            raise ValueError(f"n: required positive sizes, got {n}")
        self.n = n
        super().__init__(shape, np.int8, seed)

    def sample(self, mask: Any = None) -> np.ndarray:
        if mask is not None:
            raise ValueError("mask: MultiBinary.sample takes no mask here")
        return self.np_random.integers(0, 2, size=self.shape, dtype=np.int8)

    def contains(self, x: Any) -> bool:
        if not isinstance(x, np.ndarray):
            x = np.asarray(x)
        return bool(x.shape == self.shape and np.issubdtype(x.dtype, np.integer)
                    and np.all((x == 0) | (x == 1)))

    def __repr__(self) -> str:
        return f"MultiBinary({self.n})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, MultiBinary) and self.shape == other.shape


class MultiDiscrete(Space):
    """Arrays whose entry i is in ``[0, nvec[i])`` (dtype int64): the batched Discrete."""

    def __init__(self, nvec: Sequence[int], seed: Optional[int] = None):
        self.nvec = np.asarray(nvec, dtype=np.int64)
        if self.nvec.ndim != 1 or np.any(self.nvec <= 0):
            raise ValueError(f"nvec: required a list of positive sizes, got {nvec}")
        super().__init__(self.nvec.shape, np.int64, seed)

    def sample(self, mask: Any = None) -> np.ndarray:
        if mask is not None:
            raise ValueError("mask: MultiDiscrete.sample takes no mask here")
        return self.np_random.integers(self.nvec, dtype=np.int64)

    def contains(self, x: Any) -> bool:
        if not isinstance(x, np.ndarray):
            x = np.asarray(x)
        return bool(x.shape == self.shape and np.issubdtype(x.dtype, np.integer)
                    and np.all((x >= 0) & (x < self.nvec)))

    def __repr__(self) -> str:
        return f"MultiDiscrete({self.nvec.tolist()})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, MultiDiscrete) and np.array_equal(self.nvec, other.nvec)
