"""What ``mjx-harvest eval --policy`` accepts: a task's baseline names, run directories and
exported policy files, each optionally named for the results table as ``NAME=WHAT``.

    --policy osc gravity                    baselines (harvest: osc, gravity; ball_balance: pd, pd_clear)
    --policy osc_rl=runs/harvest_sac        a run directory (its policy.jaxexport, from its weights)
    --policy runs/harvest_sac/policy.jaxexport
    --policy best=runs/harvest_sac/policy_best.jaxexport   the run's best-evaluated chunk

A run directory's policy plays from the weights beside its artifact (``policy_weights``) as
data, so that one compiled program serves every policy of one architecture, in this process
and, through the compilation cache, in later ones. An exported policy file plays as
exported, or where a newer jax wrote it, rebuilt from the weights beside it, with a warning.
"""

import functools
import warnings
from pathlib import Path
from typing import Any, Callable, NamedTuple

import jax

from mjx_harvest import registry, trainer
from mjx_harvest.env import State
from mjx_harvest.envs import ball_balance_baselines, harvest_baselines
from mjx_harvest.export import ArtifactTooNew, load_policy, policy_info
from mjx_harvest.policy_weights import weights_path
from mjx_harvest.run_dir import RunDir

# Per task: its baseline policies by name, from the env they run in.
TASK_BASELINES = {"harvest": harvest_baselines.baselines, "ball_balance": ball_balance_baselines.baselines}


class EvalPolicy(NamedTuple):
    """A policy to evaluate and the settings it runs with.

    act: batched ``act(weights, state) -> actions [batch, act]``; weights: the arrays it
    plays with (a run's networks and observation statistics; None for baselines and
    exported artifacts, which hold their own); program: policies with the same ``program``
    (and task config) share ``act`` and so its compiled programs; param_overrides: traced
    env parameters it needs (baselines); task_config: the task config it was trained with
    (an exported policy) less its reward weights, {} for baselines; trained_reward: the
    reward weights it was trained with that differ from the task's defaults ({} for
    baselines), which the evaluation does not score with; training: how its run was
    trained, if known (``RunDir.lineage_training``: a warm-started run with its sources).
    """

    name: str
    act: Callable[[Any, State], jax.Array]
    weights: Any
    program: str
    param_overrides: dict
    task_config: dict
    training: dict | None
    trained_reward: dict = {}

    @property
    def policy(self) -> Callable[[State], jax.Array]:
        """The batched ``state -> actions [batch, act]`` with its weights in."""
        return functools.partial(self.act, self.weights)


def split_reward(task: str, trained_config: dict) -> tuple[dict, dict]:
    """``trained_config`` (a policy's task config fields) as (the fields it plays with: all
    but the config's ``reward_fields``, the reward weights that differ from the task's
    defaults), so that every row of a results table is scored with one reward."""
    defaults = registry.make_config(task)
    reward = set(type(defaults).reward_fields)
    plays = {k: v for k, v in trained_config.items() if k not in reward}
    trained_reward = {k: v for k, v in trained_config.items() if k in reward and v != getattr(defaults, k)}
    return plays, trained_reward


def _artifact(task: str, name: str, path: Path) -> EvalPolicy:
    run = RunDir(path) if path.is_dir() else None
    artifact = run.policy if run else path
    if run and not artifact.exists():
        raise FileNotFoundError(f"run directory {path} has no exported policy: write it with "
                                f"`mjx-harvest export {path}`")
    info = policy_info(artifact)
    if info["task"] != task:
        raise ValueError(f"the policy at {path} was trained on {info['task']!r}, not {task!r}")
    act, weights, program = _from_weights(artifact) if run and _has_weights(artifact) else _loaded(artifact)
    training = _training(run or RunDir(artifact.parent), artifact, info)
    plays, trained_reward = split_reward(task, info["task_config"])
    return EvalPolicy(name or info.get("run_dir", artifact.stem), lambda w, state: act(w, state.obs), weights,
                      program, {}, plays, training, trained_reward)


def _training(home: RunDir, artifact: Path, info: dict) -> dict | None:
    """How the policy at ``artifact`` was trained: where it lies in a run directory, the
    run's ``lineage_training`` with its warm-start sources, a best-evaluated policy's up to
    its own chunk; elsewhere what its info says."""
    if not home.config.exists():
        return info.get("training")
    best = artifact.resolve() == home.best_policy.resolve()
    return home.lineage_training(info.get("training") if best else None)


def _has_weights(artifact: Path) -> bool:
    """Whether the weights of ``artifact`` and its run's config.json lie beside it."""
    return weights_path(artifact).is_file() and RunDir(artifact.parent).config.is_file()


def _from_weights(artifact: Path) -> tuple[Callable, Any, str]:
    """``(act(weights, obs), weights, program)`` of the policy exported at ``artifact``,
    rebuilt from the weights beside it (``trainer.rebuilt_inference``); ``program`` names its
    learner and learner config, which with the task config fix its architecture."""
    act, weights = trainer.rebuilt_inference(artifact)
    spec = RunDir(artifact.parent).read_spec()
    return act, weights, f"{spec.algo}: {spec.algo_config!r}"


def _loaded(artifact: Path) -> tuple[Callable, Any, str]:
    """``(act(None, obs), None, program)``: ``load_policy(artifact)``, or where this jax cannot
    read it and it lies in a run directory with its weights, the policy rebuilt from them
    (``_from_weights``), with a warning."""
    try:
        exported = load_policy(artifact)
        return lambda _, obs: exported(obs), None, f"artifact: {artifact.resolve()}"
    except ArtifactTooNew:
        if not _has_weights(artifact):
            raise
    warnings.warn(f"this jax ({jax.__version__}) cannot read {artifact}, written by a newer one: playing the "
                  f"policy rebuilt from {weights_path(artifact).name} and the run's config.json", stacklevel=2)
    return _from_weights(artifact)


def resolve(task: str, text: str, env) -> EvalPolicy:
    """The policy ``text`` names for ``task`` (``env``, the task's env as evaluated, builds
    the baselines).

    Raises ValueError naming the choices when ``text`` is neither a baseline nor a path.
    """
    name, sep, what = text.rpartition("=")
    if not sep:
        what = text
    path = Path(what)
    if path.exists():
        return _artifact(task, name, path)
    baselines = TASK_BASELINES.get(task, lambda _: {})(env)
    if what not in baselines:
        choices = ", ".join(baselines) or "no baselines"
        raise ValueError(f"unknown policy {what!r} for {task}: not a run directory or exported policy file, "
                         f"and not a baseline (choose from {choices})")
    baseline = baselines[what]
    return EvalPolicy(name or what, lambda _, state: baseline.policy(state), None, f"baseline: {what}",
                      baseline.param_overrides, {}, None)
