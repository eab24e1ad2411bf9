"""Exported policy artifacts: round trip, the recorded jax version, and clear load errors."""

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax import export

import mjx_harvest
from mjx_harvest.export import export_policy, policy_info

OBS_SIZE = 4


def _policy(obs):
    """obs [b, 4] -> actions [b, 2] in [-1, 1]."""
    return jnp.tanh(obs[:, :2] - 0.5 * obs[:, 2:])


@pytest.fixture
def artifact(tmp_path):
    path = tmp_path / "policy.jaxexport"
    export_policy(_policy, OBS_SIZE, path, {"task": "point_reach"})
    return path


def test_round_trip_at_any_batch_and_the_info_beside_it(artifact):
    act = mjx_harvest.load_policy(artifact)
    for batch in (1, 5):
        obs = jax.random.normal(jax.random.PRNGKey(batch), (batch, OBS_SIZE))
        np.testing.assert_allclose(act(obs), _policy(obs), rtol=1e-6)
    info = policy_info(artifact)
    assert info == {"task": "point_reach", "obs_size": OBS_SIZE, "action_size": 2, "jax_version": jax.__version__}


def test_a_program_this_jax_cannot_read_names_both_versions_and_the_fix(artifact):
    """A StableHLO module this jax cannot parse, as a newer jax's would be, fails at load."""
    exported = export.deserialize(bytearray(artifact.read_bytes()))
    unreadable = dataclasses.replace(exported, mlir_module_serialized=exported.mlir_module_serialized[:40])
    artifact.write_bytes(unreadable.serialize())
    info = json.loads(artifact.with_suffix(".json").read_text())
    artifact.with_suffix(".json").write_text(json.dumps({**info, "jax_version": "99.0.0"}))
    with pytest.raises(ValueError, match=rf"this jax \({jax.__version__}\) cannot read .* jax 99\.0\.0.*mjx-harvest export"):
        mjx_harvest.load_policy(artifact)


def test_bytes_that_are_no_artifact_are_named_so(tmp_path):
    path = tmp_path / "policy.jaxexport"
    path.write_bytes(b"not an artifact")
    with pytest.raises(ValueError, match="not a jax.export policy artifact"):
        mjx_harvest.load_policy(path)
