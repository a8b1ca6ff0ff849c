"""``auv-train`` and ``auv-evaluate`` (also ``python -m runner.cli train|evaluate``).

Examples::

    auv-train --method per_cmaddpg --seed 0 --out runs/per_cmaddpg-s0 --learner episodes=50
    auv-evaluate --method per_cmaddpg --policy runs/per_cmaddpg-s0/policy.pt --episodes 20 --out runs/eval
    auv-evaluate --method greedy --env n_agents=9 --episodes 20 --out runs/greedy-n9

Scenario keys (``--scenario FILE.yaml`` and/or ``--env key=value``) are those of
:class:`benchmark.config.EnvConfig`; learner keys (``--learner key=value``) those of
:class:`algorithms.config.LearnerConfig` or, for ``ps_ppo``, :class:`baselines.ppo.PPOConfig`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import yaml

import fieldspec
from algorithms.config import METHODS, LearnerConfig
from baselines.heuristics import HEURISTICS
from benchmark.config import EnvConfig
from runner import numerics_setting
from runner.methods import ALL_METHODS, LEARNED  # noqa: F401  (re-exported: the CLI's choices)


SEED_MAX = 2**32 - 1  # numpy's and torch's seeds both take it


def seed_arg(flag: str):
    """An argparse type: a seed in [0, SEED_MAX], the error naming the flag."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag}: expected a whole number, got {text!r}") from None
        if not 0 <= value <= SEED_MAX:
            raise argparse.ArgumentTypeError(f"{flag}: must lie in [0, {SEED_MAX}], got {value}")
        return value

    parse.__name__ = "seed"
    return parse


def parse_pairs(pairs: list[str] | None, what: str) -> dict[str, Any]:
    """``key=value`` words (values in YAML syntax) as a dict; repeated flags are one list
    (argparse ``extend``), and a key given twice with two values is refused."""
    out: dict[str, Any] = {}
    for pair in pairs or []:
        if "=" not in pair:
            raise SystemExit(f"--{what}: expected key=value, got {pair!r}")
        key, value = pair.split("=", 1)
        try:
            parsed = yaml.safe_load(value)
        except yaml.YAMLError:
            raise SystemExit(f"--{what} {pair}: the value is not valid YAML") from None
        if isinstance(parsed, str):  # YAML 1.1 reads 1e-4 (no dot) as a string
            try:
                parsed = float(parsed)
            except ValueError:
                pass
        key = key.strip()
        if key in out and out[key] != parsed:
            raise SystemExit(f"--{what}: {key} is given twice, as {out[key]!r} and {parsed!r}; give it once")
        out[key] = parsed
    return out


def read_yaml_mapping(path: str | Path, flag: str) -> dict[str, Any]:
    """A YAML file of config keys, every failure one line naming the flag and the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except IsADirectoryError:
        raise ValueError(f"{flag} {path}: is a folder; give a YAML file") from None
    except UnicodeDecodeError:
        raise ValueError(f"{flag} {path}: not a text file (not UTF-8); give a YAML file") from None
    except FileNotFoundError:
        raise ValueError(f"{flag} {path}: no such file") from None
    except OSError as err:
        raise ValueError(f"{flag} {path}: cannot be read ({err.strerror})") from None
    try:
        loaded = yaml.safe_load(text) or {}
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ValueError(f"{flag} {path}: not valid YAML{where}") from None
    if not isinstance(loaded, dict):
        raise ValueError(f"{flag} {path}: expected a mapping of EnvConfig keys")
    return loaded


def load_scenario(path: str | None, pairs: list[str] | None) -> EnvConfig:
    values: dict[str, Any] = {}
    if path:
        values.update(read_yaml_mapping(path, "--scenario"))
    values.update(parse_pairs(pairs, "env"))
    return EnvConfig.from_mapping(values)


def keyed_checkpoint(args: argparse.Namespace, method: str, env_cfg: EnvConfig, cfg: Any, suffix: str,
                     speed: Any = None) -> Path | None:
    """``--checkpoint`` as given, or the file for this run's identity in ``--checkpoint-dir``."""
    if args.checkpoint_dir is None:
        return args.checkpoint
    from runner.files import run_key

    learner = {k: v for k, v in fieldspec.to_dict(cfg).items() if k != "checkpoint_every"}  # not what it computes
    if speed is not None:  # a speed knob can round differently (algorithms.speed): part of the identity
        learner |= fieldspec.to_dict(speed)
    seed = args.seed if getattr(args, "seeds", None) is None else list(args.seeds)
    key = run_key({"method": method, "seed": seed, "env": fieldspec.to_dict(env_cfg), "learner": learner})
    return args.checkpoint_dir / f"checkpoint-{key}{suffix}"


def writable_folder(path: Path, flag: str = "--out") -> None:
    """Fail before any compute is spent when ``path`` cannot take our files."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise ValueError(f"{flag} {path}: not writable ({err.strerror}); choose a folder you can write to") from None


def run_command(prog: str, body, interrupted: str | None = None) -> None:
    """Run a command's body; every expected failure ends in one line naming what to fix."""
    from baselines.ppo import PolicyFileError
    from runner import interrupt
    from runner.files import CheckpointError

    interrupt.install()
    try:
        body()
    except KeyboardInterrupt:
        raise SystemExit(f"{prog}: interrupted; " + (interrupted or interrupt.kept())) from None
    except (ValueError, CheckpointError, PolicyFileError) as err:
        raise SystemExit(f"{prog}: {err}") from None
    except FileNotFoundError as err:
        raise SystemExit(f"{prog}: {err.filename}: no such file") from None
    except OSError as err:
        where = f" {err.filename}" if err.filename else ""
        raise SystemExit(f"{prog}: cannot write{where}: {err.strerror or err}; free space or choose another "
                         "--out") from None


def method_arg(text: str) -> str:
    """A suite method, or a plug-in policy given as ``module:Class`` / ``file.py:Class``."""
    from runner.plugins import is_plugin

    if text in ALL_METHODS or is_plugin(text):
        return text
    raise argparse.ArgumentTypeError(f"--method: one of {', '.join(ALL_METHODS)}, or a plug-in policy as "
                                     f"package.module:Class or path/to/file.py:Class; got {text!r}")


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--method", required=True, type=method_arg, metavar="METHOD",
                        help=f"one of {', '.join(ALL_METHODS)}; auv-evaluate also takes a plug-in policy, "
                             "package.module:Class or path/to/file.py:Class (runner/plugins.py)")
    parser.add_argument("--scenario", help="YAML file of EnvConfig keys")
    parser.add_argument("--env", nargs="*", action="extend", metavar="KEY=VALUE",
                        help="EnvConfig overrides (the flag may repeat; a key given twice with two values is refused)")
    parser.add_argument("--seed", type=seed_arg("--seed"), default=0, help="training seed; for evaluation only a "
                        "label of the rows (evaluation episodes always use the shared fixed test seeds)")
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--numerics", choices=("native", "portable"), default="native",
                        help="float kernels: native (the machine's fastest; bit-identical on one CPU kind) or "
                             "portable (capped at AVX2: every x86-64 machine with AVX2 computes the same bits; "
                             "the same as AUV_NUMERICS=portable)")


def keys_help(learners: bool) -> str:
    """The valid --env (and --learner) keys with their defaults, from the typed configs."""
    from runner.methods import BUILTIN, load

    text = "--env keys (EnvConfig; lengths in m, speeds in m/s, angles in rad):\n" + fieldspec.describe(EnvConfig)
    if learners:
        text += "\n\n--learner keys for the MADDPG family (LearnerConfig):\n" + fieldspec.describe(LearnerConfig)
        for entry in BUILTIN.values():
            if entry.kind == "sb3":
                cls = load(entry.config)
                text += f"\n\n--learner keys for {entry.name} ({cls.__name__}):\n" + fieldspec.describe(cls)
    return text


def train_main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="auv-train", description="Train a learner or ps_ppo on one scenario.",
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog=keys_help(learners=True))
    _common(parser)
    parser.add_argument("--learner", nargs="*", action="extend", metavar="KEY=VALUE",
                        help="learner config overrides (the flag may repeat; a key given twice with two values is "
                             "refused)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--checkpoint", type=Path, help="checkpoint file (default: OUT/checkpoint.pt); a run "
                       "refuses one that belongs to another run")
    where.add_argument("--checkpoint-dir", type=Path, help="folder of checkpoints keyed by the run's identity "
                       "(method, seed, resolved configs): the same run resumes, a changed one starts afresh")
    parser.add_argument("--seeds", type=seed_arg("--seeds"), nargs="+", metavar="SEED",
                        help="MADDPG family: train these seeds at once in one learner (one grouped computation); "
                             "--out must then contain {seed}, each seed's folder")
    parser.add_argument("--tensorboard", type=Path, metavar="DIR",
                        help="also log every training-curve column to TensorBoard under DIR (MADDPG family: "
                             "losses, saturation, metrics, periodic evaluations; ps_ppo: SB3's own logger, with "
                             "entropy, approx. KL, explained variance)")
    parser.add_argument("--snapshot-at", type=int, nargs="+", default=[], metavar="K",
                        help="MADDPG family: also write the deployed and the best-so-far policy at the end of "
                             "training episode K (policy_ep<K>.pt, policy_best_ep<K>.pt), to score a run part-way")
    parser.add_argument("--train", metavar="SPEC",
                        help="a learned plug-in's training function, package.module:function or path/to/file.py:"
                             "function (runner/plugin_training.py); --method is then its policy class, built with "
                             "--out, and --learner's episodes, eval_interval and eval_episodes set its budget "
                             "(episodes x max_cycles environment steps) and validation schedule, as the learners'")
    parser.add_argument("--option", nargs="*", action="extend", metavar="KEY=VALUE",
                        help="options handed to a learned plug-in's training function (job.options)")
    parser.add_argument("--method-name", help="label of a learned plug-in in its curve (default: plugin)")
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads of a learned plug-in's job (the MADDPG family and ps_ppo take "
                             "--learner threads=N)")
    parser.add_argument("--checkpoint-every", type=int, default=None,
                        help="episodes between checkpoints (default 5: a few minutes of work at the paper's "
                             "settings; for ps_ppo it sets PPOConfig.checkpoint_every)")
    args = parser.parse_args(argv)
    numerics_setting.reexec_with(args.numerics)
    run_command("auv-train", lambda: _train(args))


def _train(args: argparse.Namespace) -> None:
    env_cfg = load_scenario(args.scenario, args.env)
    overrides = parse_pairs(args.learner, "learner")
    if args.seeds is not None:
        if args.method not in METHODS:
            raise ValueError("--seeds: only the MADDPG family trains several seeds in one learner, "
                             f"not {args.method!r}")
        if "{seed}" not in str(args.out):
            raise ValueError("--out: with --seeds it must contain {seed} (each seed's output folder)")
        if len(set(args.seeds)) != len(args.seeds):
            raise ValueError(f"--seeds: seeds must be distinct, got {args.seeds}")
        outs = [Path(str(args.out).replace("{seed}", str(seed))) for seed in args.seeds]
    else:
        outs = [args.out]
    for out in outs:
        writable_folder(out)
    if args.checkpoint_dir is not None:
        writable_folder(args.checkpoint_dir, "--checkpoint-dir")
    elif args.checkpoint is not None:
        writable_folder(args.checkpoint.parent, "--checkpoint")
    from runner.plugins import is_plugin

    if args.train is not None:
        if not is_plugin(args.method):
            raise ValueError(f"--train: names a learned plug-in's training function; --method must then be its "
                             f"policy class (package.module:Class), not {args.method!r}")
        return _train_plugin(args, env_cfg, overrides)
    if args.method in HEURISTICS or is_plugin(args.method):
        raise ValueError(f"method {args.method!r} needs no training; evaluate it directly (auv-evaluate), or give a "
                         "learned plug-in's training function with --train")
    from contextlib import ExitStack

    from runner.files import OutputLock

    with ExitStack() as locks:  # each output folder is this run's alone until it ends
        for seed, out in zip(args.seeds or [args.seed], outs):
            locks.enter_context(OutputLock(out, {"command": "auv-train", "method": args.method, "seed": seed}))
        _train_locked(args, env_cfg, overrides, outs)


def _train_plugin(args: argparse.Namespace, env_cfg: EnvConfig, overrides: dict) -> None:
    """A learned plug-in on the learners' budget and validation schedule (runner/plugin_training.py)."""
    from algorithms.speed import split_learner_keys
    from runner.files import OutputLock
    from runner.methods import PLUGIN_BUDGET_OF
    from runner.plugin_training import train_plugin

    if args.threads < 1:
        raise ValueError(f"--threads: must be >= 1, got {args.threads}")
    keys = {k: v for k, v in split_learner_keys(overrides)[0].items()
            if k in ("episodes", "eval_interval", "eval_episodes")}  # a plug-in's budget and schedule
    learner = LearnerConfig.for_method(PLUGIN_BUDGET_OF, **keys, warmup_episodes=0)
    name = args.method_name or "plugin"
    ckpt = args.checkpoint_dir or args.out / "checkpoint"
    with OutputLock(args.out, {"command": "auv-train", "method": name, "seed": args.seed}):
        train_plugin(name, args.train, args.method, env_cfg, args.seed, learner.episodes * env_cfg.max_cycles,
                     args.out, ckpt, learner.eval_interval * env_cfg.max_cycles, learner.eval_episodes,
                     args.threads, parse_pairs(args.option, "option"),
                     fieldspec.to_dict(LearnerConfig.for_method(PLUGIN_BUDGET_OF, **{**split_learner_keys(overrides)[0],
                                                                             **keys, "warmup_episodes": 0})))


def _train_locked(args: argparse.Namespace, env_cfg: EnvConfig, overrides: dict, outs: list[Path]) -> None:
    from runner.files import remove_stale_temporaries

    from runner.methods import BUILTIN, load

    entry = BUILTIN[args.method]
    if entry.kind == "sb3":  # its config holds its checkpoint interval
        if args.checkpoint_every is not None:
            overrides = {**overrides, "checkpoint_every": args.checkpoint_every}
        cfg = load(entry.config).from_mapping(overrides)
        ckpt = keyed_checkpoint(args, args.method, env_cfg, cfg, ".pt")
        remove_stale_temporaries(ckpt or args.out / "checkpoint.pt")
        load(entry.train)(env_cfg, cfg, args.seed, args.out, ckpt, tensorboard=args.tensorboard)
    else:
        from runner.train import train_learner

        from algorithms.speed import SpeedConfig, split_learner_keys

        learner_keys, speed_keys = split_learner_keys(overrides)
        cfg = LearnerConfig.for_method(args.method, **learner_keys)
        speed = SpeedConfig.from_mapping(speed_keys)
        every = 5 if args.checkpoint_every is None else args.checkpoint_every
        if every < 1:
            raise ValueError("--checkpoint-every: must be >= 1")
        ckpt = keyed_checkpoint(args, args.method, env_cfg, cfg, ".pt", speed)
        remove_stale_temporaries(ckpt or outs[0] / "checkpoint.pt")
        late = [k for k in args.snapshot_at if not 1 <= k < cfg.episodes]
        if late:
            raise ValueError(f"--snapshot-at: {late} not within training episodes 1..{cfg.episodes - 1} (the last "
                             "episode's policy is policy.pt)")
        if args.seeds is None:
            train_learner(args.method, env_cfg, cfg, args.seed, args.out, ckpt, every, tensorboard=args.tensorboard,
                          speed=speed, snapshots=tuple(args.snapshot_at))
        else:
            from runner.train import train_learners

            train_learners(args.method, env_cfg, cfg, list(args.seeds), outs, ckpt or outs[0] / "checkpoint.pt", every,
                           tensorboard=args.tensorboard, speed=speed, snapshots=tuple(args.snapshot_at))


def make_policy(method: str, policy_path: Path | None, threads: int = 1):
    """An evaluation policy for any method of the suite."""
    if method in HEURISTICS:
        return HEURISTICS[method]()
    from runner.plugins import is_plugin, load_plugin

    if is_plugin(method):  # a learned plug-in's class is built with its training folder
        folder = None if policy_path is None else (policy_path if policy_path.is_dir() else policy_path.parent)
        return load_plugin(method, folder)
    if policy_path is None:
        raise ValueError(f"method {method!r} is learned: pass --policy with its trained policy file")
    from runner.methods import BUILTIN, load

    policy = load(BUILTIN[method].policy)(policy_path, threads=threads)
    if BUILTIN[method].kind != "learner":
        return policy
    if policy.method != method:
        raise ValueError(f"--policy {policy_path} holds a {policy.method!r} policy, not {method!r}")
    return policy


def evaluate_main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="auv-evaluate", description="Evaluate a method on fixed evaluation seeds.",
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog=keys_help(learners=False))
    _common(parser)
    parser.add_argument("--policy", type=Path, help="trained policy (policy.pt or policy.zip) for learned methods")
    parser.add_argument("--episodes", type=int, default=20, help="evaluation episodes, one per seed")
    parser.add_argument("--on", choices=("test", "validation"), default="test",
                        help="which seeds: the test seeds every report scores (default), or the validation seeds "
                             "that training's periodic evaluation and any tuning use")
    parser.add_argument("--first-episode", type=int, default=0, metavar="K",
                        help="score on episodes K..K+EPISODES-1 of the chosen seeds (default 0): a study's fresh "
                             "test episodes, which no earlier run met")
    parser.add_argument("--scenario-name", help="label of the scenario in the tables (default: the --scenario "
                        "file's name, as the pipeline's scenario files are named; custom where only --env is given)")
    parser.add_argument("--method-name", help="label of the method in the tables (default: --method; the pipeline "
                        "labels an ablation variant's rows with its name)")
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads (results are bit-identical only at a fixed count; default 1)")
    args = parser.parse_args(argv)
    numerics_setting.reexec_with(args.numerics)
    run_command("auv-evaluate", lambda: _evaluate(args), interrupted="evaluation writes no checkpoint; the same "
                "command starts it again from its first episode")


def _evaluate(args: argparse.Namespace) -> None:
    if args.threads < 1:
        raise ValueError(f"--threads: must be >= 1, got {args.threads}")
    import torch

    torch.set_num_threads(args.threads)
    from runner.evaluate import SEED_RANGE
    from runner.files import OutputLock

    if not 1 <= args.episodes <= SEED_RANGE:
        raise ValueError(f"--episodes: must lie in [1, {SEED_RANGE}] (one test seed each), got {args.episodes}")
    if not 0 <= args.first_episode <= SEED_RANGE - args.episodes:
        raise ValueError(f"--first-episode: must lie in [0, {SEED_RANGE - args.episodes}] (the seed range less "
                         f"--episodes), got {args.first_episode}")
    env_cfg = load_scenario(args.scenario, args.env)
    writable_folder(args.out)
    policy = make_policy(args.method, args.policy, args.threads)
    if args.scenario_name is None:
        args.scenario_name = Path(args.scenario).stem if args.scenario and not args.env else "custom"
    labels = {"method": args.method_name or args.method, "scenario": args.scenario_name, "seed": args.seed}
    with OutputLock(args.out, {"command": "auv-evaluate", **labels}):
        _evaluate_locked(args, env_cfg, policy, labels)


def _evaluate_locked(args: argparse.Namespace, env_cfg: EnvConfig, policy, labels: dict) -> None:
    from runner.evaluate import evaluate_policy, evaluation_seeds, validation_seeds
    from runner.files import write_json, write_table
    from runner.provenance import provenance

    def report(k, n, row):
        print(f"[eval {labels['method']} {args.scenario_name} seed {args.seed}] episode {k}/{n}  "
              f"targets {row['targets_detected']:.0f}  explore {row['exploration_rate']:.3f}  "
              f"uncertainty {row['uncertainty']:.1f}", flush=True)

    seeds = (validation_seeds(args.episodes, args.first_episode) if args.on == "validation"
             else evaluation_seeds(args.episodes, first=args.first_episode))
    episodes, series = evaluate_policy(policy, env_cfg, seeds, labels, report)
    write_table(args.out / "episodes.csv", episodes)
    write_table(args.out / "series.csv.gz", series)
    config = {"method": args.method, "env": fieldspec.to_dict(env_cfg),
              "policy": str(args.policy) if args.policy else None, "episodes": args.episodes, "seeds": args.on}
    write_json(args.out / "provenance.json", provenance(config, args.seed, args.threads))


def identity_main(argv: list[str] | None = None) -> None:
    """Print (or, with --record, store) the digests that prove a change computes the same bits."""
    import argparse
    import json

    from runner import identity

    ap = argparse.ArgumentParser(prog="auv-bench identity", description=identity_main.__doc__)
    ap.add_argument("--record", type=Path,
                    help="add this CPU kind's digests to a record file (tests/data/identity.json)")
    ap.add_argument("--numerics", choices=("native", "portable"), default="native",
                    help="portable: the digests under AUV_NUMERICS=portable (runner/numerics_setting.py)")
    args = ap.parse_args(argv)
    numerics_setting.reexec_with(args.numerics)
    digests = identity.digests()
    print(json.dumps({identity.record_key(): {"label": identity.cpu_kind(), **digests}}, indent=1))
    if args.record:
        identity.add_to_record(args.record, digests)
        print(f"recorded for CPU kind {identity.cpu_kind()} in {args.record}", file=sys.stderr)


# `auv-bench COMMAND`: every user-facing tool, each a module's main (its own --help)
COMMANDS = {
    "train": ("runner.cli:train_main", "train a learned method (auv-train)"),
    "evaluate": ("runner.cli:evaluate_main", "evaluate any method on the test or validation seeds (auv-evaluate)"),
    "curve": ("analysis.curve_summary:main", "what a training run's curve.csv says about learning"),
    "learning-check": ("runner.learning_check:main", "train a learner on a few seeds and set it beside the heuristics"),
    "compare-reference": ("analysis.against_reference:main", "a rerun's report against a committed reference"),
    "trends": ("analysis.trend_signs:main", "signs of f1, f2 and targets found along each sweep, where intervals part"),
    "cost": ("analysis.projection:main", "a config's training cost, projected from measured runs"),
    "marl-eval": ("analysis.marl_eval_check:main", "check a report's marl-eval exports with marl-eval's own pipeline"),
    "marl-eval-sets": ("analysis.export:main", "write a report's marl-eval set files again from its marl_eval.json"),
    "progress": ("runner.progress:main", "where a pipeline run is, weighted by each job's expected time"),
    "identity": ("runner.cli:identity_main", "the digests that prove a change computes the same bits"),
}


def main(argv: list[str] | None = None) -> None:
    """``auv-bench COMMAND ...`` (also ``python -m runner.cli COMMAND ...``)."""
    import importlib

    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        lines = ["usage: auv-bench COMMAND [options]   (auv-bench COMMAND --help for each)", "", "commands:"]
        lines += [f"  {name:<18} {help}" for name, (_, help) in COMMANDS.items()]
        text = "\n".join(lines)
        if argv and argv[0] not in ("-h", "--help"):
            raise SystemExit(f"auv-bench: unknown command {argv[0]!r}\n\n{text}")
        print(text)
        return
    target, _ = COMMANDS[argv[0]]
    module, func = target.split(":")
    fn = getattr(importlib.import_module(module), func)
    if func == "main":  # a tool's own argparse reads sys.argv
        sys.argv = [f"auv-bench {argv[0]}", *argv[1:]]
        fn()
    else:
        fn(argv[1:])


if __name__ == "__main__":
    main()
