"""Running statistics against numpy over the concatenated samples."""

import jax
import numpy as np

from mjx_harvest.agents.running_stats import init_stats, normalize, update_stats


def test_matches_numpy_over_all_batches():
    rng = np.random.default_rng(0)
    batches = [rng.normal(3.0, 2.0, size=(n, 5)) for n in (1, 7, 64, 3)]
    stats = init_stats(5)
    for b in batches:
        stats = jax.jit(update_stats)(stats, b)
    everything = np.concatenate(batches)
    np.testing.assert_allclose(stats.mean, everything.mean(axis=0), rtol=1e-5)
    np.testing.assert_allclose(stats.std, everything.std(axis=0), rtol=1e-4)
    z = normalize(stats, everything)
    np.testing.assert_allclose(np.asarray(z).mean(axis=0), 0.0, atol=1e-4)


def test_identity_before_any_sample():
    x = np.array([1.0, -2.0])
    np.testing.assert_allclose(normalize(init_stats(2), x), x)
