"""Default learner settings of ``mjx-harvest train`` per task, algorithm and platform.

``cpu`` presets train for a few minutes on a laptop-class CPU (a smoke-sized run on
harvest, whose every agent step is 500 physics steps); ``gpu`` presets are the real runs
on one H100. Any field can still be set with ``--config key=value``.
"""

import jax

# The SAC settings that keep harvest's actor near the actions its buffer holds (see below).
HARVEST_SAC_BRAKE = dict(bc_weight=4.0, actor_lr_scale=0.1, uniform_warmup=False, init_alpha=0.02)

PRESETS: dict[tuple[str, str], dict[str, dict]] = {
    # Harvest SAC pulls its actor toward the buffer's actions (bc_weight 4): without it every
    # CPU trial's deterministic policy left the OSC baseline's actions within about a hundred
    # updates and fell to 0% success; with it (64 envs) one seed ended at 56% after 12,800 env
    # steps, another at 44% after 25,600, 13 to 15 points above the OSC on the same episodes
    # (README); bc_weight 16 froze the policy below the OSC. Those runs also had the actor at a
    # tenth of the critics' rate, warm-up from the initial policy and temperature 0.02, as
    # both presets have (with BC, uniform warm-up actions would pull the actor toward noise).
    ("harvest", "sac"): {
        "cpu": dict(num_envs=16, total_env_steps=1024, buffer_size=100_000, batch_size=128, updates_per_step=4,
                    learning_starts=256, chunk_train_steps=16, eval_episodes=16, **HARVEST_SAC_BRAKE),
        "gpu": dict(num_envs=1024, total_env_steps=409_600, buffer_size=1_000_000, batch_size=1024,
                    updates_per_step=32, learning_starts=20_480, learning_rate=3e-4, chunk_train_steps=20,
                    eval_episodes=256, **HARVEST_SAC_BRAKE),
    },
    # PPO's exploration starts at a standard deviation of 0.22 (log std -1.5) around the OSC
    # baseline (action 0), as SAC's does, rather than 1 (5.5 cm of target spread, not 25): on
    # the CPU (64 envs, 40 train steps) its deterministic policy harvested 84% of 64 layouts
    # where the OSC gets 44% (README). 25 train steps of 2048 envs are 256M physics steps:
    # about 200 s at the rates of benchmarks/results/harvest_speed.json (not yet measured).
    ("harvest", "ppo"): {
        "cpu": dict(num_envs=16, unroll_length=10, num_minibatches=4, total_env_steps=2560, chunk_train_steps=2,
                    init_log_std=-1.5, eval_episodes=16),
        "gpu": dict(num_envs=2048, unroll_length=10, num_minibatches=16, update_epochs=4,
                    total_env_steps=512_000, chunk_train_steps=5, hidden=(256, 256), init_log_std=-1.5,
                    eval_episodes=256),
    },
    ("point_reach", "sac"): {
        "cpu": dict(num_envs=16, total_env_steps=24_000, buffer_size=20_000, learning_rate=1e-3, updates_per_step=2,
                    learning_starts=1000, hidden=(64, 64), init_alpha=0.1, chunk_train_steps=250),
    },
    ("point_reach", "ppo"): {
        "cpu": dict(num_envs=32, unroll_length=16, total_env_steps=200_000, chunk_train_steps=39),
    },
    # The paper's SAC (two critics, batch 128, Adam 1e-4, gamma 0.99, clip 1) on the CPU, its
    # default temperature 1 kept (0.05 learnt slower here). The GPU run departs from the paper
    # in batch 512 and Adam 3e-4: far more data per update step from 1024 parallel envs.
    ("ball_balance", "sac"): {
        "cpu": dict(num_envs=32, total_env_steps=200_000, buffer_size=200_000, batch_size=128, updates_per_step=8,
                    learning_starts=5_000, chunk_train_steps=250, eval_episodes=16),
        "gpu": dict(num_envs=1024, total_env_steps=4_096_000, buffer_size=1_000_000, batch_size=512,
                    learning_rate=3e-4, updates_per_step=32, learning_starts=102_400,
                    chunk_train_steps=100, eval_episodes=256),
    },
}


def platform() -> str:
    """``gpu`` when jax runs on a GPU, else ``cpu``."""
    return "gpu" if jax.default_backend() == "gpu" else "cpu"


def preset(task: str, algo: str, which: str = "auto") -> dict:
    """The preset overrides for ``task`` and ``algo`` on ``which`` platform (``auto``: this
    one); a task without a GPU preset uses its CPU one; {} for pairs without presets."""
    by_platform = PRESETS.get((task, algo), {})
    which = platform() if which == "auto" else which
    return by_platform.get(which, by_platform.get("cpu", {}))
