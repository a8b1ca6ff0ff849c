"""Microseconds per statement of the env step, timed inside the running step.

Usage: ``python -m perf.profile_env [--agents 6] [--steps 10000] [--top 20]``. Each
statement of ``AUVSearchEnv.step`` and of its named parts (``PARTS``) gets a clock read after it
(the functions' own source, rewritten with ``ast``), and random-action steps run as in ``perf/env.py``.
Timed in the running step, each numpy call costs about twice what it costs alone in a loop
(colder caches and branch predictors), which is why this times it in place. The clock reads
add about 0.1 us a statement; the total beside the sum says how much.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import ast  # noqa: E402
import inspect  # noqa: E402
import textwrap  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from benchmark import env as env_module  # noqa: E402


# the env step's named parts (benchmark/env.py: each named by the paper's equations), timed statement by statement
PARTS = ("step", "_move_auvs", "_move_targets", "_sense", "_update_beliefs", "_rewards", "_step_outputs")


def instrumented(name: str, acc: np.ndarray, labels: list[str], last: list[float]):
    """``AUVSearchEnv.<name>`` with ``acc[i] +=`` the seconds of its ``i``-th statement (a statement
    that calls another timed part counts only its own time)."""
    src = textwrap.dedent(inspect.getsource(getattr(env_module.AUVSearchEnv, name)))
    fn = ast.parse(src).body[0]
    body = [ast.parse("_tick(-1)").body[0]]
    for st in fn.body:
        if isinstance(st, ast.Expr) and isinstance(st.value, ast.Constant):
            continue  # the docstring
        labels.append(f"{name}: " + ast.get_source_segment(src, st).splitlines()[0].strip()[:64])
        body += [st, ast.parse(f"_tick({len(labels) - 1})").body[0]]
    fn.body = body

    def _tick(i: int) -> None:
        now = time.perf_counter()
        if i >= 0:
            acc[i] += now - last[0]
        last[0] = time.perf_counter()

    namespace = {**vars(env_module), "_tick": _tick}
    exec(compile(ast.fix_missing_locations(ast.Module([fn], [])), env_module.__file__, "exec"), namespace)
    return namespace[name]


def instrument(env, acc: np.ndarray, labels: list[str]) -> None:
    """Time every statement of ``env``'s step and of its parts, in place (this env only). One clock
    serves them all, so the step's statement that calls a part counts only what follows the part's
    last statement, and the statements' times add up to the step's."""
    last = [0.0]
    for name in PARTS:
        setattr(env, name, instrumented(name, acc, labels, last).__get__(env))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, default=6)
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--top", type=int, default=20, help="statements to print, costliest first")
    args = parser.parse_args()
    labels: list[str] = []
    acc = np.zeros(200)
    env = env_module.AUVSearchEnv(n_agents=args.agents)
    instrument(env, acc, labels)
    rng = np.random.default_rng(0)
    space = env.action_space(env.possible_agents[0])
    pool = [{a: rng.uniform(space.low, space.high).astype(space.dtype) for a in env.possible_agents}
            for _ in range(256)]

    def run(steps: int) -> None:
        env.reset(seed=0)
        for i in range(steps):
            if not env.agents:
                env.reset()
            env.step(pool[i % len(pool)])

    run(1000)  # warm-up
    acc[:] = 0.0
    start = time.perf_counter()
    run(args.steps)
    total = (time.perf_counter() - start) / args.steps * 1e6
    per = acc[: len(labels)] / args.steps * 1e6
    for i in np.argsort(-per)[: args.top]:
        print(f"{per[i]:7.1f} us  {labels[i]}")
    print(f"statements' sum {per.sum():.1f} us of {total:.1f} us a step ({args.agents} AUVs; clock reads included)")


if __name__ == "__main__":
    main()
