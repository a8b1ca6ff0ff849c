"""What a pipeline job asks a scheduler for, computed from the job's own config.

A SLURM job asks for memory and time up front; a fixed figure either starves the paper's
config or asks a small node for more than it has (the tiny config's batched-seeds job once
asked 36 GB). These estimates scale with what the job holds and does:

* memory: the replay's frames at the configured capacity (observations stored once per
  frame, pose values apart when the networks read them as numbers, the global state for
  the CNN critic, sum trees for prioritized replay), times the seeds one job trains, plus
  a fixed allowance for the interpreter, torch and the compiled kernels (``BASE_MB``,
  the measured max RSS of a tiny training job) and 25% headroom;
* time: episodes x steps x (the env and acting cost per step + the update's cost per
  update / ``update_every``), the update's cost scaled from one measured point by the
  work it does (agents^2 x batch: the target-actor pass of every agent's minibatch), times
  ``SAFETY``, plus a start-up allowance. A job past its runtime is resubmitted by the
  profile's retries and resumes from its checkpoint, so an underestimate costs a restart,
  not the run.

The measured points (`scripts/bench_learner.py` and the default run's `benchmark:` files,
this 2-core machine, one thread) are constants below, each with its source.
"""

from __future__ import annotations

import math

from algorithms.config import LearnerConfig
from benchmark.config import EnvConfig

BASE_MB = 1500  # max RSS of a training job with a tiny replay (torch, compiled kernels, envs)
HEADROOM = 1.25
# One update of PER-CMADDPG, 6 AUVs, batch 128, one thread: 130 ms (the default run's
# benchmark files: 40 episodes x 100 updates in about 9 min per seed beside one other job)
UPDATE_MS_AT = {"ms": 130.0, "agents": 6, "batch": 128}
STEP_MS = 1.5  # env step, acting and storing one transition, 6 AUVs (scripts/bench_env.py, bench_learner.py)
SAFETY = 1.5
STARTUP_MIN = 10


def replay_bytes_per_frame(env: EnvConfig, learner: LearnerConfig) -> int:
    """Bytes one replay frame takes (observations, state, actions, rewards, flags, priorities)."""
    a, lo = env.n_agents, env.obs_size
    channels = 4 + (4 if env.obs_pose else 0)
    pose = 4 if env.obs_pose and learner.pose_input == "vector" else 0
    obs = a * (channels - pose) * lo * lo * 4 + a * pose * 4
    state = 4 * env.grid_x * env.grid_y * 4 if learner.encoder == "cnn" else 0
    trees = 2 * a * 8 if learner.replay == "prioritized" else 0  # one sum tree per agent, two nodes per leaf
    return obs + state + a * 4 + a * 4 + 2 + trees


def train_mem_mb(env: EnvConfig, learner: LearnerConfig, seeds: int = 1) -> int:
    """Memory to ask for a training job of ``seeds`` seeds in one learner."""
    replay = (learner.buffer_capacity + 2) * replay_bytes_per_frame(env, learner) * seeds
    return int(math.ceil((BASE_MB + replay / 2**20) * HEADROOM / 100.0) * 100)


def update_ms(env: EnvConfig, learner: LearnerConfig) -> float:
    ref = UPDATE_MS_AT
    return ref["ms"] * (env.n_agents / ref["agents"]) ** 2 * learner.batch_size / ref["batch"]


def train_runtime_min(env: EnvConfig, learner: LearnerConfig, seeds: int = 1) -> int:
    """Minutes to ask for a training job of ``seeds`` seeds (run one after another in time)."""
    steps = learner.episodes * env.max_cycles
    per_step = STEP_MS * env.n_agents / 6 + update_ms(env, learner) / learner.update_every
    return int(math.ceil(SAFETY * steps * per_step * seeds / 60_000 + STARTUP_MIN))
