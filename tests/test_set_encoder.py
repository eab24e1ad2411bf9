"""The deep-sets torso against numpy, and its place in PPO's and SAC's networks."""

import jax
import numpy as np
import pytest

import mjx_harvest
from mjx_harvest.agents import ppo
from mjx_harvest.agents.ppo.networks import PolicyParams
from mjx_harvest.agents.ppo.train import PPOConfig, make_networks
from mjx_harvest.agents.running_stats import init_stats
from mjx_harvest.agents.sac.networks import make_sac_networks
from mjx_harvest.agents.sac.train import SACConfig, make_setup
from mjx_harvest.agents.set_encoder import SetTorso, set_columns
from mjx_harvest.export import export_policy

SETS = ((2, 3, 4),)  # 3 items of 4 numbers at columns 2..13 of 15
OBS = 15
WIDTH = 5


def _numpy_torso(params, obs):
    """What SetTorso should compute, by hand: silu Dense, then Dense, per item; max, mean."""
    mlp = params["params"]["MLP_0"]
    w0, b0 = (np.asarray(mlp["Dense_0"][k]) for k in ("kernel", "bias"))
    w1, b1 = (np.asarray(mlp["Dense_1"][k]) for k in ("kernel", "bias"))
    items = obs[..., 2:14].reshape(*obs.shape[:-1], 3, 4)
    h = items @ w0 + b0
    encoded = (h / (1 + np.exp(-h))) @ w1 + b1
    rest = np.concatenate([obs[..., :2], obs[..., 14:]], axis=-1)
    return np.concatenate([rest, encoded.max(axis=-2), encoded.mean(axis=-2)], axis=-1)


def test_set_torso_matches_numpy_and_ignores_the_items_order():
    torso = SetTorso(SETS, WIDTH)
    obs = np.asarray(jax.random.normal(jax.random.PRNGKey(0), (6, OBS)))
    params = torso.init(jax.random.PRNGKey(1), obs)
    out = np.asarray(torso.apply(params, obs))
    assert out.shape == (6, OBS - 12 + 2 * WIDTH)
    np.testing.assert_allclose(out, _numpy_torso(params, obs), rtol=1e-5, atol=1e-6)
    items = obs[:, 2:14].reshape(6, 3, 4)
    swapped = obs.copy()
    swapped[:, 2:14] = items[:, [2, 0, 1]].reshape(6, 12)
    np.testing.assert_allclose(torso.apply(params, swapped), out, rtol=1e-6, atol=1e-6)
    assert not np.allclose(out[:, 3:], np.asarray(torso.apply(params, obs + 1.0))[:, 3:])


def test_sets_that_do_not_fit_the_observation_are_refused():
    rest, items = set_columns(OBS, SETS)
    np.testing.assert_array_equal(rest, [0, 1, 14])
    np.testing.assert_array_equal(items[0][1], [6, 7, 8, 9])
    for sets in (((4, 3, 4),), ((0, 2, 2), (3, 1, 2))):  # past the end; overlapping at column 3
        with pytest.raises(ValueError, match="does not fit"):
            set_columns(OBS, sets)


@pytest.mark.parametrize("build", [lambda env: make_networks(PPOConfig(set_width=8), env),
                                   lambda env: make_setup(SACConfig(set_width=8), env)], ids=["ppo", "sac"])
def test_set_width_needs_an_env_with_sets(build):
    with pytest.raises(ValueError, match="set_width=8.*observe_obstacles=true"):
        build(mjx_harvest.make("point_reach"))


@pytest.mark.parametrize("config", [PPOConfig, SACConfig])
def test_a_negative_set_width_is_refused(config):
    with pytest.raises(ValueError, match="set_width"):
        config(set_width=-1).check()


def test_ppo_networks_encode_the_sets_they_are_given():
    networks = ppo.make_ppo_networks(OBS, 2, (8,), sets=SETS, set_width=WIDTH)
    params = networks.init(jax.random.PRNGKey(0))
    assert set(params.policy["params"]) == {"SetTorso_0", "MLP_0", "log_std"}
    assert set(params.value["params"]) == {"SetTorso_0", "MLP_0"}
    assert params.policy["params"]["MLP_0"]["Dense_0"]["kernel"].shape == (3 + 2 * WIDTH, 8)
    plain = ppo.make_ppo_networks(OBS, 2, (8,)).init(jax.random.PRNGKey(0))
    assert set(plain.policy["params"]) == {"MLP_0", "log_std"}


def test_sac_networks_encode_the_sets_in_the_actor_and_each_critic():
    networks = make_sac_networks(OBS, 2, (8,), sets=SETS, set_width=WIDTH)
    actor, critic = networks.init(jax.random.PRNGKey(0))
    assert set(actor["params"]) == {"SetTorso_0", "MLP_0"}
    assert set(critic["params"]) == {"SetTorso_0", "MLP_0", "SetTorso_1", "MLP_1"}
    assert critic["params"]["MLP_1"]["Dense_0"]["kernel"].shape == (3 + 2 * WIDTH + 2, 8)
    _, plain_critic = make_sac_networks(OBS, 2, (8,)).init(jax.random.PRNGKey(0))
    assert set(plain_critic["params"]) == {"MLP_0", "MLP_1"}


def test_an_exported_set_encoded_policy_acts_as_the_original(tmp_path):
    """The torso's column selection exports with a symbolic batch size."""
    networks = ppo.make_ppo_networks(OBS, 2, (8,), sets=SETS, set_width=WIDTH)
    params = PolicyParams(obs_stats=init_stats(OBS), policy=networks.init(jax.random.PRNGKey(0)).policy)
    act = ppo.make_inference_fn(networks)

    def deterministic(obs):
        return act(params, obs, jax.random.PRNGKey(0), True)

    export_policy(deterministic, OBS, tmp_path / "policy.jaxexport", {"task": "test"})
    loaded = mjx_harvest.load_policy(tmp_path / "policy.jaxexport")
    for batch in (1, 5):
        obs = jax.random.normal(jax.random.PRNGKey(batch), (batch, OBS))
        np.testing.assert_allclose(loaded(obs), deterministic(obs), rtol=1e-5, atol=1e-6)
