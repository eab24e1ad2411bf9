"""Unrolled small linear algebra against numpy."""

import numpy as np

from mjx_harvest import small_linalg


def _spd(rng, n):
    a = rng.normal(size=(n, n))
    return a @ a.T + n * np.eye(n)


def test_cholesky_and_solve_match_numpy():
    rng = np.random.default_rng(0)
    for n in (1, 3, 7, 9):
        a, b = _spd(rng, n), rng.normal(size=(n, 3))
        lower = np.asarray(small_linalg.cholesky(a))
        np.testing.assert_allclose(lower, np.linalg.cholesky(a), rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(small_linalg.cho_solve(lower, b), np.linalg.solve(a, b), rtol=1e-4, atol=1e-5)


def test_inverse_3x3_matches_numpy():
    a = np.random.default_rng(1).normal(size=(3, 3))
    np.testing.assert_allclose(small_linalg.inverse_3x3(a), np.linalg.inv(a), rtol=1e-4, atol=1e-5)
