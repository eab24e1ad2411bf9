"""The layout of a training run's directory and its resolved config.

    RUN_DIR/config.json        task, algorithm, seeds and every config field, resolved
    RUN_DIR/metrics.jsonl      one JSON row per seed per chunk (see ``metrics_log``)
    RUN_DIR/tensorboard/seedK  TensorBoard event files, one folder per seed
    RUN_DIR/checkpoints/       orbax checkpoints of the train state, one per saved chunk
    RUN_DIR/curves.png         learning curves
    RUN_DIR/policy.jaxexport   the exported deterministic policy (``export``)
    RUN_DIR/policy.json        what the exported policy is for (task, config, sizes)
    RUN_DIR/policy.weights.msgpack  its learned weights, for any jax (``policy_weights``)
    RUN_DIR/policy_best.*      the same for the best-evaluated chunk's best seed, written during
                               training (its .json also names the chunk, its evaluation, the
                               training so far)
    RUN_DIR/summary.json       written when the run finishes: algo, seeds, wall clock, env steps,
                               the device, commit and command that trained it
"""

import dataclasses
import json
from pathlib import Path
from typing import Any

from mjx_harvest import registry
from mjx_harvest.algorithms import get_algorithm
from mjx_harvest.metrics_log import read_rows


# What a stage of a curriculum lists of its run's training (``RunDir.lineage_training``), and
# those of them that belong to one stage, not to the whole: its compilation, its device, its
# code and the command that trained it (``trainer.finish`` writes them into the summary).
STAGE_KEYS = ("wall_clock_s", "env_steps", "finished", "compile_s", "device", "commit", "command")
OWN_STAGE_KEYS = ("compile_s", "device", "commit", "command")


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """What a run trains: a task with its config, a learner with its config, the seeds, and
    the run whose learned networks it starts from (``init_from``, a run directory; None:
    fresh networks)."""

    task: str
    task_config: Any
    algo: str
    algo_config: Any
    seeds: int
    seed: int
    init_from: str | None = None

    def to_json(self) -> dict:
        return {"task": self.task, "task_config": dataclasses.asdict(self.task_config),
                "algo": self.algo, "algo_config": dataclasses.asdict(self.algo_config),
                "seeds": self.seeds, "seed": self.seed, "init_from": self.init_from}

    @classmethod
    def new(cls, task: str, algo: str, algo_fields: dict, task_fields: dict, seeds: int = 1,
            seed: int = 0, init_from: str | None = None) -> "RunSpec":
        """The spec of ``algo`` on ``task`` with these config fields, every one checked
        (a bad name or value raises ValueError naming it)."""
        algo_config = get_algorithm(algo).config_class().validated(**algo_fields)
        return cls(task=task, task_config=registry.make_config(task, **task_fields), algo=algo,
                   algo_config=algo_config, seeds=seeds, seed=seed, init_from=init_from)

    @classmethod
    def from_json(cls, data: dict) -> "RunSpec":
        """The spec ``to_json`` wrote, every config field checked again."""
        algo_class = get_algorithm(data["algo"]).config_class
        return cls(task=data["task"], task_config=registry.make_config(data["task"], **data["task_config"]),
                   algo=data["algo"], algo_config=algo_class().validated(**data["algo_config"]),
                   seeds=data["seeds"], seed=data["seed"], init_from=data.get("init_from"))


class RunDir:
    """Paths inside one run directory."""

    def __init__(self, root: Path):
        self.root = Path(root)

    config = property(lambda self: self.root / "config.json")
    metrics = property(lambda self: self.root / "metrics.jsonl")
    tensorboard = property(lambda self: self.root / "tensorboard")
    checkpoints = property(lambda self: (self.root / "checkpoints").absolute())
    curves = property(lambda self: self.root / "curves.png")
    policy = property(lambda self: self.root / "policy.jaxexport")
    policy_info = property(lambda self: self.root / "policy.json")
    best_policy = property(lambda self: self.root / "policy_best.jaxexport")
    best_policy_info = property(lambda self: self.root / "policy_best.json")
    summary = property(lambda self: self.root / "summary.json")

    def training(self) -> dict | None:
        """How the run was trained: ``summary.json`` (``finished`` False where the time limit
        stopped it, True where it ran to the end or the summary predates the flag); for a run
        cut short (killed, no summary), ``algo``, ``seeds`` and the last logged chunk's
        ``wall_clock_s`` (s) and ``env_steps`` (per seed) with ``finished`` False; None before
        any chunk."""
        if self.summary.exists():
            return {"finished": True, **json.loads(self.summary.read_text())}
        rows = read_rows(self.metrics)
        if not rows:
            return None
        spec = self.read_spec()
        last = max(rows, key=lambda row: row["chunk"])
        return {"algo": spec.algo, "seeds": spec.seeds, "wall_clock_s": last["wall_clock_s"],
                "env_steps": last["env_steps"], "finished": False}

    def lineage_training(self, own: dict | None = None) -> dict | None:
        """``training()`` of the policy as a whole, or with ``own`` (a best-evaluated policy's
        training up to its chunk) in its place. For a run warm-started (``init_from``) from
        another, followed back to a run trained from fresh networks, ``stages`` lists each
        run's ``{"run_dir", "wall_clock_s", "env_steps", "finished", "compile_s", "device",
        "commit", "command", "evaluations"}`` (``STAGE_KEYS`` where its summary has them;
        ``evaluations()``, where it has any), the first trained first, and ``wall_clock_s``
        (s) and ``env_steps`` (per seed) are their sums.
        A source no longer on disk (looked for as given, then beside this run) heads the list
        as ``{"run_dir", "missing": True}``, nothing of it counted. None before any chunk of
        this run; ValueError for a chain of ``init_from`` that comes back to a run."""
        own = own or self.training()
        if own is None:
            return None
        stages = [_stage(self, own)]
        run, seen = self, {self.root.resolve()}
        while (source := run.read_spec().init_from) is not None:
            found = next((RunDir(p) for p in (Path(source), run.root.parent / Path(source).name)
                          if (p / "config.json").exists()), None)
            before = found.training() if found else None
            if before is None:
                stages.insert(0, {"run_dir": source, "missing": True})
                break
            if found.root.resolve() in seen:
                raise ValueError(f"{found.root} is warm-started from itself through init_from: fix its config.json")
            seen.add(found.root.resolve())
            stages.insert(0, _stage(found, before))
            run = found
        if len(stages) == 1:
            return own
        counted = [s for s in stages if not s.get("missing")]
        own = {k: v for k, v in own.items() if k not in OWN_STAGE_KEYS}  # a stage's, in its entry
        return {**own, "wall_clock_s": sum(s["wall_clock_s"] for s in counted),
                "env_steps": sum(s["env_steps"] for s in counted), "stages": stages}

    def evaluations(self) -> list[dict]:
        """The in-training evaluations of the seed the run exports (``best_seed``), chunk by
        chunk: ``{"env_steps", "wall_clock_s", NAME: value}`` for each ``eval_NAME`` of the
        chunk's ``metrics.jsonl`` row (e.g. ``success``, ``energy_j`` for harvest); the
        chunks logged without an evaluation left out."""
        seed = self.best_seed()
        return [{"env_steps": row["env_steps"], "wall_clock_s": row["wall_clock_s"],
                 **{k.removeprefix("eval_"): v for k, v in row.items() if k.startswith("eval_")}}
                for row in read_rows(self.metrics) if row["seed"] == seed and any(k.startswith("eval_") for k in row)]

    def best_seed(self) -> int:
        """The seed the run exported (its summary's ``best_seed``), 0 for a run cut short."""
        return json.loads(self.summary.read_text())["best_seed"] if self.summary.exists() else 0

    def write_spec(self, spec: RunSpec) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        self.config.write_text(json.dumps(spec.to_json(), indent=2) + "\n")

    def read_spec(self) -> RunSpec:
        """The run's spec; a clear error when the folder is not a run directory."""
        if not self.config.exists():
            raise FileNotFoundError(f"{self.root} is not a run directory: it has no config.json "
                                    "(start a run with `mjx-harvest train TASK --out DIR`)")
        return RunSpec.from_json(json.loads(self.config.read_text()))


def _stage(run: RunDir, training: dict) -> dict:
    """One entry of ``RunDir.lineage_training``'s ``stages``: ``STAGE_KEYS`` where the
    summary has them, ``evaluations`` where the run logged any."""
    evaluations = run.evaluations()
    return {"run_dir": str(run.root), **{k: training[k] for k in STAGE_KEYS if k in training},
            **({"evaluations": evaluations} if evaluations else {})}
