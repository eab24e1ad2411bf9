"""benchmarks/compile_reuse.py: a second run that changes only a traced task parameter."""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import compile_reuse  # noqa: E402

CONFIG = ("num_envs=4", "unroll_length=4", "total_env_steps=32", "chunk_train_steps=2", "hidden=(8,8)",
          "num_minibatches=2", "eval_episodes=2")


def test_a_traced_parameter_changed_shares_every_program(tmp_path):
    """point_reach's max_speed is traced: both runs lower init, chunk and evaluate alike."""
    out = tmp_path / "reuse.json"
    compile_reuse.main(task="point_reach", algo="ppo", config=CONFIG, override=("max_speed=0.5",), out=out)
    result = json.loads(out.read_text())
    assert {"device", "date", "commit", "command", "cpu_count"} <= set(result)
    first, second = result["rows"]
    assert (first["override"], second["override"]) == ([], ["max_speed=0.5"])
    assert result["same_programs"] == {"init": True, "chunk": True, "evaluate": True}
    assert result["compile_speedup"] == first["compile_s"] / second["compile_s"]


def test_a_static_field_changed_shares_nothing(tmp_path):
    """observe_distance changes the observation's size: no program is the same."""
    out = tmp_path / "reuse.json"
    compile_reuse.main(task="point_reach", algo="ppo", config=CONFIG, override=("observe_distance=true",), out=out)
    assert not any(json.loads(out.read_text())["same_programs"].values())
