"""The in-kernel noise generator (dogwalk_env.noise): distribution, independence, determinism."""

import numba as nb
import numpy as np
import pytest
from scipy import stats

import dogwalk_env
from dogwalk_env import noise
from dogwalk_env.layout import N_NORMALS, NOISE_DIM


@nb.njit
def _rows(key, first, count, n_normals, dim):
    out = np.empty((count, dim))
    for t in range(count):
        noise.noise_row_into(key, first + t, n_normals, out[t])
    return out


def _key(seed):
    return noise.first_key(np.random.default_rng(seed))


def test_normals_and_uniforms_have_the_right_distribution():
    rows = _rows(_key(0), 0, 40_000, N_NORMALS, NOISE_DIM)
    z = rows[:, : N_NORMALS].ravel()  # 840,000 normals
    assert abs(z.mean()) < 5 * 1 / np.sqrt(z.size)
    assert z.var() == pytest.approx(1.0, abs=0.01)
    assert abs(stats.skew(z)) < 0.02 and abs(stats.kurtosis(z)) < 0.04
    assert stats.kstest(z, "norm").pvalue > 1e-3
    # The ziggurat's tail (|z| > R = 3.4426, drawn by its own rejection loop) has the normal's mass.
    r = 3.442619855899
    expected = 2 * stats.norm.sf(r) * z.size
    assert abs((np.abs(z) > r).sum() - expected) < 5 * np.sqrt(expected)
    u = rows[:, N_NORMALS :].ravel()
    assert u.min() >= 0.0 and u.max() < 1.0
    assert stats.kstest(u, "uniform").pvalue > 1e-3


def test_rows_keys_and_channels_are_uncorrelated():
    a = _rows(_key(1), 0, 20_000, N_NORMALS, NOISE_DIM)
    b = _rows(_key(2), 0, 20_000, N_NORMALS, NOISE_DIM)
    bound = 5 / np.sqrt(len(a))
    assert abs(np.corrcoef(a[:-1, 0], a[1:, 0])[0, 1]) < bound  # consecutive rows
    assert abs(np.corrcoef(a[:, 0], a[:, 1])[0, 1]) < bound  # channels within a row
    assert abs(np.corrcoef(a[:, 3], b[:, 3])[0, 1]) < bound  # two episodes' keys
    nxt = _rows(np.uint64(noise.next_key(_key(1))), 0, 20_000, N_NORMALS, NOISE_DIM)
    assert abs(np.corrcoef(a[:, 5], nxt[:, 5])[0, 1]) < bound  # an episode and the next


def test_a_row_depends_only_on_key_and_index():
    key = _key(3)
    whole = _rows(key, 0, 50, N_NORMALS, NOISE_DIM)
    assert _rows(key, 30, 20, N_NORMALS, NOISE_DIM).tobytes() == whole[30:].tobytes()
    assert noise.next_keys(np.array([key, key], dtype=np.uint64))[1] == noise.next_key(key)


def test_each_reset_draws_a_new_noise_episode():
    env = dogwalk_env.parallel_env(scenario="case1", sensor_noise=True)
    first, _ = env.reset(seed=4)
    second, _ = env.reset()
    again, _ = env.reset(seed=4)
    assert first["asv"].tobytes() == again["asv"].tobytes()
    assert first["asv"].tobytes() != second["asv"].tobytes()
