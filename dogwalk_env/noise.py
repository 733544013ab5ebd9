"""Sensor noise drawn inside the compiled kernels, so the single and the batched env draw it in parallel
code with no Python call per reset or step.

- Uniform bits: a counter-based SplitMix64 (Steele, Lea & Flood, "Fast splittable pseudorandom number
  generators", OOPSLA 2014): draw ``j`` of noise row ``t`` of an episode with key ``K`` is
  ``mix64(K + (t * ROW_STRIDE + j + 1) * GAMMA)``, i.e. one contiguous stretch of the SplitMix64 sequence
  seeded with ``K``. A row depends only on (K, t): no generator state to carry, and any tank's row can be
  drawn on any thread.
- Normals: Marsaglia & Tsang's ziggurat ("The Ziggurat Method for Generating Random Variables", J. Stat.
  Softw. 5(8), 2000) with 128 layers and the constants of Doornik's ZIGNOR ("An Improved Ziggurat Method
  to Generate Normal Random Samples", 2005), which draws the layer and the uniform from independent bits.
- Episode keys: the env draws the first key from its noise generator when it is seeded and moves to
  :func:`next_key` at every reset, so episode ``e``'s noise is a function of the seed and ``e`` only.

``tests/dogwalk_env/test_noise.py`` checks the moments and distribution of both outputs and the independence of
rows, keys and channels.
"""

from __future__ import annotations

import math
from typing import Final

import numba as nb
import numpy as np

from dogwalk_env.layout import N_DVL, N_DVL_DROPOUT, N_NORMALS, N_SONAR_SECTORS

#: SplitMix64's increment (the golden ratio in 64-bit fixed point) and its output mix (Stafford's Mix13).
_GAMMA: Final = np.uint64(0x9E3779B97F4A7C15)
_M1: Final = np.uint64(0xBF58476D1CE4E5B9)
_M2: Final = np.uint64(0x94D049BB133111EB)
#: An odd constant, different from GAMMA, that moves one episode key to the next.
_KEY_STEP: Final = np.uint64(0xD1B54A32D192ED03)
_S30, _S27, _S31, _S11, _S12 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11), np.uint64(12)
#: Draws reserved per noise row (a row uses NOISE_DIM of them plus ~1 % ziggurat rejections).
ROW_STRIDE: Final[int] = 1 << 20
_ROW_SHIFT: Final = np.uint64(20)
_ONE: Final = np.uint64(1)
_LAYER_MASK: Final = np.uint64(127)
_TO_UNIT: Final[float] = 2.0**-53
_TO_OPEN: Final[float] = 2.0**-52


def _ziggurat_tables() -> tuple[np.ndarray, np.ndarray]:
    """Layer edges x[0..128] and ratios x[i+1] / x[i] of the 128-layer normal ziggurat (Doornik 2005)."""
    c, r, v = 128, 3.442619855899, 9.91256303526217e-3
    x = np.zeros(c + 1)
    x[0] = v / math.exp(-0.5 * r * r)
    x[1] = r
    for i in range(2, c):
        x[i] = math.sqrt(-2.0 * math.log(v / x[i - 1] + math.exp(-0.5 * x[i - 1] ** 2)))
    x[c] = 0.0
    return x, x[1:] / x[:-1]


_ZIG_X, _ZIG_RATIO = _ziggurat_tables()
_ZIG_R: Final[float] = float(_ZIG_X[1])


@nb.njit(cache=True, inline="always")
def _mix64(z: np.uint64) -> np.uint64:
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@nb.njit(cache=True)
def next_key(key: np.uint64) -> np.uint64:
    """The noise key of the episode after the one with ``key``."""
    return _mix64(key + _KEY_STEP)


@nb.njit(cache=True)
def next_keys(keys: np.ndarray) -> np.ndarray:
    """:func:`next_key` of every key in a uint64 array (a new array)."""
    out = np.empty_like(keys)
    for i in range(keys.shape[0]):
        out[i] = next_key(keys[i])
    return out


@nb.njit(cache=True, inline="always")
def _draw(key: np.uint64, counter: np.uint64) -> tuple[np.uint64, np.uint64]:
    """(64 random bits, next counter) of the stream ``key``."""
    counter = counter + _ONE
    return _mix64(key + counter * _GAMMA), counter


@nb.njit(cache=True, inline="always")
def _open_unit(bits: np.uint64) -> float:
    """A uniform strictly inside (0, 1) from the top 52 bits, (k + 1/2) 2^-52 (exact in float64; never 0,
    for the logarithms of the tail)."""
    return (float(bits >> _S12) + 0.5) * _TO_OPEN


@nb.njit(cache=True, inline="always")
def _normal(key: np.uint64, counter: np.uint64) -> tuple[float, np.uint64]:
    """(one standard normal, next counter): ZIGNOR, layer from the low 7 bits, uniform from the top 52."""
    while True:
        bits, counter = _draw(key, counter)
        u = 2.0 * _open_unit(bits) - 1.0
        i = int(bits & _LAYER_MASK)
        if abs(u) < _ZIG_RATIO[i]:  # inside the layer's rectangle: ~99 % of draws
            return u * _ZIG_X[i], counter
        if i == 0:  # the base layer's tail beyond R (Marsaglia 1964)
            while True:
                b1, counter = _draw(key, counter)
                b2, counter = _draw(key, counter)
                x = math.log(_open_unit(b1)) / _ZIG_R
                y = math.log(_open_unit(b2))
                if -2.0 * y >= x * x:
                    return (x - _ZIG_R if u < 0.0 else _ZIG_R - x), counter
        x = u * _ZIG_X[i]
        f0 = math.exp(-0.5 * (_ZIG_X[i] * _ZIG_X[i] - x * x))
        f1 = math.exp(-0.5 * (_ZIG_X[i + 1] * _ZIG_X[i + 1] - x * x))
        b, counter = _draw(key, counter)
        if f1 + _open_unit(b) * (f0 - f1) < 1.0:
            return x, counter


@nb.njit(cache=True)
def noise_row_into(key: np.uint64, row: int, n_normals: int, out: np.ndarray) -> np.uint64:
    """Row ``row`` of the episode ``key``: ``n_normals`` standard normals, then uniforms in [0, 1).
    Returns the stream's counter after the last draw (:func:`layout_row_into` goes on from it)."""
    counter = np.uint64(row) << _ROW_SHIFT
    for j in range(n_normals):
        out[j], counter = _normal(key, counter)
    for j in range(n_normals, out.shape[0]):
        bits, counter = _draw(key, counter)
        out[j] = float(bits >> _S11) * _TO_UNIT
    return counter


@nb.njit(cache=True)
def layout_row_into(key: np.uint64, row: int, out: np.ndarray) -> None:
    """Row ``row`` of the episode ``key`` in ``layout.NOISE`` order into ``out`` [NOISE_DIM]: the first
    N_DVL entries as :func:`noise_row_into` draws them (so those draws keep their bits whatever is
    appended), then the DVL's two normals and its dropout uniform, then the sonar sectors' normals, from
    the same stream (each block goes on from the counter the last one left, so appending keeps bits)."""
    counter = noise_row_into(key, row, N_NORMALS, out[:N_DVL])
    for j in range(N_DVL, N_DVL_DROPOUT):
        out[j], counter = _normal(key, counter)
    for j in range(N_DVL_DROPOUT, N_SONAR_SECTORS):
        bits, counter = _draw(key, counter)
        out[j] = float(bits >> _S11) * _TO_UNIT
    for j in range(N_SONAR_SECTORS, out.shape[0]):
        out[j], counter = _normal(key, counter)


def first_key(rng: np.random.Generator) -> np.uint64:
    """The key an env draws from its noise generator when it is seeded (one 64-bit draw)."""
    return np.uint64(rng.integers(0, np.iinfo(np.uint64).max, dtype=np.uint64, endpoint=True))
