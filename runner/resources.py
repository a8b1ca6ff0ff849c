"""What a pipeline job asks a scheduler for, computed from the job's own config.

A SLURM job asks for memory and time up front; a fixed figure either starves the paper's
config or asks a small node for more than it has (the tiny config's batched-seeds job once
asked 36 GB). These estimates scale with what the job holds and does:

* memory: the replay at the configured capacity, as the replay itself counts it
  (:func:`algorithms.replay.replay_nbytes`: frames, state, sum trees), times the seeds one
  job trains, plus
  a fixed allowance for the interpreter, torch and the compiled kernels (``BASE_MB``,
  the measured max RSS of a tiny training job) and 25% headroom;
* time: episodes x steps x (the env and acting cost per step + the update's cost per
  update / ``update_every``), the update's cost scaled from one measured point by the
  work it does (agents^2 x batch: the target-actor pass of every agent's minibatch), times
  ``SAFETY``, plus a start-up allowance. A job past its runtime is resubmitted by the
  profile's retries and resumes from its checkpoint, so an underestimate costs a restart,
  not the run.

The measured points (`perf/learner.py` and the default run's `benchmark:` files,
this 2-core machine, one thread) are constants below, each with its source.
"""

from __future__ import annotations

import math

from algorithms.config import LearnerConfig
from algorithms.replay import replay_nbytes
from benchmark.config import EnvConfig

BASE_MB = 1500  # max RSS of a training job with a tiny replay (torch, compiled kernels, envs)
HEADROOM = 1.25
# One update of PER-CMADDPG, 6 AUVs, batch 128, one thread, on the slower of the two machines
# measured (AMD EPYC, AVX2; the Intel Xeon's is faster), nothing else running:
# `python -m perf.variants --agents 6 --batch 128 --rounds 5 --variant default
# --variant pose_input=folded` gave 119.8 ms (108.4 folded). Before it, 130 ms from the
# default run's benchmark files (40 episodes x 100 updates in about 9 min a seed, contended).
UPDATE_MS_AT = {"ms": 119.8, "agents": 6, "batch": 128}
# Env step, acting and storing one transition, 6 AUVs: a warm-up episode (no updates) of the
# default-budget runs took 0.6-0.9 s a seed for 500 steps on the AMD EPYC
# (three seeds in one learner, beside one other job); the env step alone is 0.28 ms of it
# (`python -m perf.env --steps 10000 --rounds 5`: 3,605-3,657 steps/s).
STEP_MS = 1.5
SAFETY = 1.5
STARTUP_MIN = 10


def train_mem_mb(env: EnvConfig, learner: LearnerConfig, seeds: int = 1) -> int:
    """Memory to ask for a training job of ``seeds`` seeds in one learner."""
    from benchmark.env import POSE_CHANNELS, STATE_BINARY_CHANNELS

    pose = len(POSE_CHANNELS) if env.obs_pose else 0
    obs_shape = (4 + pose, env.obs_size, env.obs_size)
    state = (4, env.grid_y, env.grid_x) if learner.encoder == "cnn" else None
    replay = replay_nbytes(learner.buffer_capacity, env.n_agents, obs_shape, 1, state, env.n_agents,
                           learner.replay == "prioritized", pose, STATE_BINARY_CHANNELS) * seeds
    return int(math.ceil((BASE_MB + replay / 2**20) * HEADROOM / 100.0) * 100)


def update_ms(env: EnvConfig, learner: LearnerConfig) -> float:
    ref = UPDATE_MS_AT
    return ref["ms"] * (env.n_agents / ref["agents"]) ** 2 * learner.batch_size / ref["batch"]


STARTUP_EXPECTED_MIN = 0.5  # what a training job's start-up takes on a quiet machine (imports, envs, first episode)


def _work_minutes(env: EnvConfig, learner: LearnerConfig, seeds: int) -> float:
    """Minutes of stepping and updating a training job does on the measured machine."""
    steps = learner.episodes * env.max_cycles
    per_step = STEP_MS * env.n_agents / 6 + update_ms(env, learner) / learner.update_every
    return steps * per_step * seeds / 60_000


def expected_train_minutes(env: EnvConfig, learner: LearnerConfig, seeds: int = 1) -> float:
    """Minutes a training job of ``seeds`` seeds is expected to take on the measured machine,
    one job per core: the estimate without the safety factor and start-up allowance a
    scheduler is asked for (a run's expected length and its progress weights)."""
    return _work_minutes(env, learner, seeds) + STARTUP_EXPECTED_MIN


def train_runtime_min(env: EnvConfig, learner: LearnerConfig, seeds: int = 1) -> int:
    """Minutes to ask for a training job of ``seeds`` seeds (run one after another in time)."""
    return int(math.ceil(SAFETY * _work_minutes(env, learner, seeds) + STARTUP_MIN))


# PS-PPO: 148 s for 100 episodes of the default scenario at one thread (the default run's
# `benchmark:` files, 6 AUVs, SB3's rollouts and updates together), scaled by fleet size
PPO_SECONDS_PER_EPISODE_AT = {"s": 1.48, "agents": 6}


def _ppo_work_minutes(env: EnvConfig, episodes: int) -> float:
    per_episode = PPO_SECONDS_PER_EPISODE_AT["s"] * env.n_agents / PPO_SECONDS_PER_EPISODE_AT["agents"]
    return episodes * per_episode * env.max_cycles / 500 / 60


def expected_ppo_minutes(env: EnvConfig, episodes: int) -> float:
    """Minutes a PS-PPO training job is expected to take on the measured machine (as
    :func:`expected_train_minutes`, without the scheduler's safety factor)."""
    return _ppo_work_minutes(env, episodes) + STARTUP_EXPECTED_MIN


def ppo_runtime_min(env: EnvConfig, episodes: int) -> int:
    """Minutes to ask for a PS-PPO training job of ``episodes`` episodes."""
    per_episode = PPO_SECONDS_PER_EPISODE_AT["s"] * env.n_agents / PPO_SECONDS_PER_EPISODE_AT["agents"]
    return int(math.ceil(SAFETY * episodes * per_episode * env.max_cycles / 500 / 60 + STARTUP_MIN))
