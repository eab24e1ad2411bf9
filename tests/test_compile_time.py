"""benchmarks/compile_time.py: serial against parallel compilation, each in its own process."""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import compile_time  # noqa: E402


def test_compile_time_measures_every_program_both_ways(tmp_path):
    """A PPO run whose last chunk is shorter (5 train steps in chunks of 2): four programs,
    traced and compiled in each mode; serial mode times each, and its total is their sum."""
    out = tmp_path / "compile_time.json"
    config = ("num_envs=4", "unroll_length=4", "total_env_steps=80", "chunk_train_steps=2", "hidden=(8,8)",
              "num_minibatches=2", "eval_episodes=2")
    compile_time.main(task="point_reach", algo="ppo", config=config, out=out)
    result = json.loads(out.read_text())
    assert {"device", "date", "commit", "command", "cpu_count"} <= set(result)
    serial, parallel = result["rows"]
    assert (serial["mode"], parallel["mode"]) == ("serial", "parallel")
    assert serial["programs"] == parallel["programs"] == ["init", "chunk", "evaluate", "rest_chunk"]
    assert serial["num_envs"] == parallel["num_envs"] == 4
    assert set(serial["per_program_compile_s"]) == set(serial["per_program_lower_s"]) == set(serial["programs"])
    assert abs(sum(serial["per_program_lower_s"].values()) - serial["lower_s"]) < 1e-9
    assert all(t > 0 for t in serial["per_program_compile_s"].values())
    assert abs(sum(serial["per_program_compile_s"].values()) - serial["compile_s"]) < 1e-9
    assert all(r["trace_s"] > 0 and r["lower_s"] > 0 and r["compile_s"] > 0 for r in result["rows"])
    assert result["speedup"] == serial["compile_s"] / parallel["compile_s"]
