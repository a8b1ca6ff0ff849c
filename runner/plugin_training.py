"""Your own learned method in the pipeline: a training entry point on the learners' protocol.

A learned plug-in names a training function and a policy class::

    plugins:
      - {name: mine, train: "mypkg.mine:train", policy: "mypkg.mine:MinePolicy"}

The pipeline calls ``train(job)`` once per training seed with a :class:`TrainingJob`: the
scenario's env constructor (``job.make_env()``, a PettingZoo ``ParallelEnv`` whose every step
is counted), the seed, the budget in environment steps (``job.env_steps``: the MADDPG
family's ``learner.episodes`` x ``max_cycles``, so every learned method trains on as many
fleet steps), an output folder and a checkpoint folder. The function saves what its policy
needs in ``job.out_dir``; the pipeline then builds ``MinePolicy(job.out_dir)`` (the suite's
policy protocol: ``reset(env, seed)``, ``act(obs) -> {agent: action}``) and scores it on the
test seeds as it scores every method. Its training curve is recorded for it: one row per
training episode the env saw (team return and the episode's final metrics), and, where the
function calls ``job.validate(policy)`` (every ``job.validate_every`` steps is the learners'
schedule), the noise-free evaluation on the validation seeds, as the learners' periodic
evaluation; the pipeline adds one at the end, of the saved policy.

The budget is a bound on every environment step the job's process takes, not only those of
``job.make_env()``: while ``train(job)`` runs, every env of the task, however it is built
(``auv_search_v2.parallel_env()``, ``AUVSearchEnv(...)``, a wrapper or vector env around one, in
this process), counts against it (:func:`counted_steps`). A step beyond ``job.env_steps``
raises :class:`BudgetSpent`; a function that catches it and returns is refused all the same, in
one line naming the steps it used, and nothing of its run is recorded. The steps used, and how
many of them were taken outside ``job.make_env()``'s envs, are in the provenance. An env built
in another process (a subprocess vector env) is not counted: give such a learner
``job.make_env`` as its env factory. A killed job starts again from the top unless the
function resumes from ``job.checkpoint_dir`` itself; if it does, calling ``job.checkpoint()``
when it writes its own checkpoint keeps the step count and curve with it.
"""

from __future__ import annotations

import json
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd

import fieldspec
from benchmark.config import EnvConfig
from benchmark.env import AUVSearchEnv
from runner import interrupt
from runner.files import write_json, write_table

RECORDER_FILE = "plugin_recorder.json"  # the step count and curve, beside the plug-in's own checkpoint
CURVE_METRICS = ("exploration_rate", "uncertainty", "targets_detected", "detected_cells")


class BudgetSpent(RuntimeError):
    """A learned plug-in stepped its envs beyond ``job.env_steps``."""


class _Recorder:
    """Every training episode the job's envs play: steps, returns, final metrics."""

    def __init__(self, budget: int, method: str, seed: int):
        self.budget, self.method, self.seed = budget, method, seed
        self.steps = 0
        self.outside = 0  # steps of envs not built by job.make_env()
        self.overspent = 0  # steps refused past the budget
        self.validation_envs: set[int] = set()  # ids of job.validate's envs while it runs: not counted
        self.rows: list[dict[str, Any]] = []
        self.evals: list[tuple[int, dict[str, float]]] = []

    def take(self, env: AUVSearchEnv) -> None:
        """Count one step of ``env`` against the budget, or refuse it past the budget."""
        interrupt.check()  # a Ctrl-C that a callback swallowed stops the run here (runner/interrupt.py)
        if id(env) in self.validation_envs:  # the suite's own validation episodes: not training
            return
        if self.steps >= self.budget:
            self.overspent += 1
            raise BudgetSpent(f"the budget of {self.budget} environment steps is spent (the learners' episodes x "
                              "max_cycles); stop training at job.env_steps")
        self.steps += 1
        if not isinstance(env, RecordedEnv):
            self.outside += 1

    def state(self) -> dict[str, Any]:
        return {"steps": self.steps, "outside": self.outside, "rows": self.rows, "evals": self.evals}

    def restore(self, state: dict[str, Any]) -> None:
        self.steps, self.rows = int(state["steps"]), list(state["rows"])
        self.outside = int(state.get("outside", 0))
        self.evals = [(int(s), dict(e)) for s, e in state["evals"]]

    def curve(self) -> pd.DataFrame:
        """One row per finished training episode; each validation on the last episode it followed."""
        rows = [dict(r) for r in self.rows] or [{"method": self.method, "seed": self.seed, "episode": 0,
                                                 "env_steps": self.steps, "team_return": np.nan}]
        for steps, figures in self.evals:
            done = [k for k, r in enumerate(rows) if r["env_steps"] <= steps]
            rows[done[-1] if done else 0].update(figures)
        return pd.DataFrame(rows)


@contextmanager
def counted_steps(recorder: _Recorder):
    """Count every step of every env of the task in this process against ``recorder``'s budget
    while the block runs: the task's own ``step`` is wrapped, so no construction escapes it."""
    plain = AUVSearchEnv.step

    def step(env, actions):
        if not (isinstance(env, RecordedEnv) and env._recorder is recorder):  # those count themselves
            recorder.take(env)
        return plain(env, actions)

    AUVSearchEnv.step = step
    try:
        yield recorder
    finally:
        AUVSearchEnv.step = plain


class RecordedEnv(AUVSearchEnv):
    """The task's env, each episode recorded (its steps are counted by :func:`counted_steps`)."""

    def __init__(self, cfg: EnvConfig, recorder: _Recorder):
        super().__init__(cfg)
        self._recorder, self._return = recorder, 0.0

    def step(self, actions):
        rec = self._recorder
        rec.take(self)
        out = super().step(actions)
        self._return += float(sum(out[1].values()))
        if not self.agents:  # the episode ended
            final = self.metrics()
            rec.rows.append({"method": rec.method, "seed": rec.seed, "episode": len(rec.rows), "env_steps": rec.steps,
                             "team_return": self._return,
                             **{m: (np.nan if final[m] is None else final[m]) for m in CURVE_METRICS}})
            self._return = 0.0
        return out

    def reset(self, seed=None, options=None):
        self._return = 0.0
        return super().reset(seed=seed, options=options)


@dataclass
class TrainingJob:
    """What a learned plug-in's ``train(job)`` is given (module docstring)."""

    env_config: EnvConfig
    seed: int
    env_steps: int
    out_dir: Path
    checkpoint_dir: Path
    validate_every: int = 0  # environment steps between validations on the learners' schedule (0: none)
    validation_episodes: int = 2
    threads: int = 1
    options: dict[str, Any] = field(default_factory=dict)
    method: str = "plugin"
    learner: dict[str, Any] = field(default_factory=dict)  # the learners' resolved settings, to match if wanted
    _recorder: _Recorder = field(init=False, repr=False)
    resumed: bool = field(default=False, init=False)  # an earlier session's steps restored (checkpoint())

    def identity(self) -> dict[str, Any]:
        """What makes two sessions one run: a recorder of another run is never resumed."""
        return {"method": self.method, "seed": self.seed, "env_steps": self.env_steps,
                "env": fieldspec.to_dict(self.env_config), "options": self.options}

    def __post_init__(self) -> None:
        self._recorder = _Recorder(self.env_steps, self.method, self.seed)
        saved = self.checkpoint_dir / RECORDER_FILE
        if saved.exists():
            try:
                state = json.loads(saved.read_text())
            except ValueError:
                raise ValueError(f"{saved}: not whole JSON; remove it (and the plug-in's checkpoint beside it) to "
                                 "start the run afresh") from None
            theirs = state.get("identity")
            if theirs != json.loads(json.dumps(self.identity())):
                who = (f"{theirs.get('method')} seed {theirs.get('seed')}" if isinstance(theirs, dict)
                       else "a run that recorded no identity")
                raise ValueError(f"--checkpoint-dir {self.checkpoint_dir}: holds the recorder of another run ({who}); "
                                 "give each run its own checkpoint folder, or remove it to start afresh")
            self._recorder.restore(state)
            self.resumed = True

    def make_env(self) -> AUVSearchEnv:
        """A fresh env of the scenario (a PettingZoo ParallelEnv); its steps count against the budget."""
        return RecordedEnv(self.env_config, self._recorder)

    @property
    def steps_used(self) -> int:
        return self._recorder.steps

    @property
    def steps_left(self) -> int:
        return self.env_steps - self._recorder.steps

    def validate(self, policy: Any) -> dict[str, float]:
        """The policy, noise-free, on the validation seeds (the learners' periodic evaluation),
        recorded in the curve at the steps used so far; returns its figures (``eval_*``)."""
        from runner.train import periodic_evaluation

        def validation_env(cfg: EnvConfig) -> AUVSearchEnv:
            env = AUVSearchEnv(cfg)
            self._recorder.validation_envs.add(id(env))
            return env

        try:
            figures = periodic_evaluation(policy, self.env_config, self.validation_episodes, validation_env)
        finally:
            self._recorder.validation_envs.clear()
        self._recorder.evals.append((self._recorder.steps, figures))
        return figures

    def curve(self) -> pd.DataFrame:
        """The training curve recorded so far (what ``curve.csv`` holds)."""
        return self._recorder.curve()

    def checkpoint(self) -> None:
        """Keep the step count and curve in ``checkpoint_dir`` (call it where you checkpoint)."""
        write_json(self.checkpoint_dir / RECORDER_FILE, {**self._recorder.state(), "identity": self.identity()})


def load_entry(spec: str) -> Callable:
    """The function ``package.module:function`` or ``path/to/file.py:function`` names."""
    from runner.plugins import resolve

    return resolve(spec, "train", "function")


def train_plugin(name: str, train: str, policy: str, env_cfg: EnvConfig, seed: int, env_steps: int,
                 out_dir: Path, checkpoint_dir: Path, validate_every: int, validation_episodes: int,
                 threads: int = 1, options: dict[str, Any] | None = None,
                 learner: dict[str, Any] | None = None) -> pd.DataFrame:
    """Run a learned plug-in's training entry point; write ``curve.csv``, ``plugin.json`` (what
    evaluation loads) and ``provenance.json`` to ``out_dir``; return the curve."""
    import torch

    from runner.plugins import load_plugin, resolve
    from runner.provenance import provenance

    torch.set_num_threads(threads)
    out_dir, checkpoint_dir = Path(out_dir), Path(checkpoint_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    checkpoint_dir.mkdir(parents=True, exist_ok=True)
    job = TrainingJob(env_cfg, seed, env_steps, out_dir, checkpoint_dir, validate_every, validation_episodes,
                      threads, dict(options or {}), name, dict(learner or {}))
    fn = load_entry(train)
    resolve(policy, "policy", "class")  # a missing policy class is refused before the budget is spent
    started = time.perf_counter()
    print(f"[train {name} seed {seed}] {train}: a budget of {env_steps} environment steps"
          + (f", resumed at step {job.steps_used}" if job.steps_used else ""), flush=True)
    with counted_steps(job._recorder):
        fn(job)
    if job._recorder.overspent:
        raise BudgetSpent(f"{name} seed {seed}: refused, it tried to step beyond its budget of {env_steps} environment "
                          f"steps (used {job.steps_used}, {job._recorder.outside} of them outside job.make_env()'s envs, "
                          f"and {job._recorder.overspent} more refused); nothing of this run is recorded")
    trained = load_plugin(policy, out_dir)  # what evaluation will load, loaded once here
    if validate_every > 0:
        job.validate(trained)  # the last point of the curve: the policy that is scored
    curve = job.curve()
    if job.steps_used < env_steps:
        print(f"[train {name} seed {seed}] note: used {job.steps_used} of its {env_steps} environment steps", flush=True)
    write_table(out_dir / "curve.csv", curve)
    write_json(out_dir / "plugin.json", {"name": name, "policy": policy, "train": train, "options": job.options})
    config = {"method": name, "train": train, "policy": policy, "options": job.options,
              "env": fieldspec.to_dict(env_cfg), "env_steps": env_steps, "steps_used": job.steps_used,
              "steps_outside_job_envs": job._recorder.outside,
              "learner": job.learner, "validate_every": validate_every, "validation_episodes": validation_episodes,
              "train_s": time.perf_counter() - started}
    write_json(out_dir / "provenance.json", provenance(config, seed, threads))
    (checkpoint_dir / RECORDER_FILE).unlink(missing_ok=True)  # done: a rerun starts afresh
    print(f"[train {name} seed {seed}] done: {len(job._recorder.rows)} episodes, {job.steps_used} steps, "
          f"{(time.perf_counter() - started) / 60:.1f} min", flush=True)
    return curve
