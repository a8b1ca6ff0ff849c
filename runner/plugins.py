"""Your own method in the benchmark: an evaluation policy given by import path.

A plug-in is any class with the suite's policy protocol (:mod:`baselines`): constructed
with no arguments, ``reset(env, seed)`` at the start of each episode (``env`` is the
PettingZoo ``ParallelEnv``, ``seed`` the episode's test seed) and ``act(obs) -> {agent:
action}``. Name it as ``package.module:Class`` (importable from the working directory) or
``path/to/file.py:Class`` (a file anywhere). ``auv-evaluate --method SPEC`` evaluates it on
the same test seeds as every method; the pipeline's ``plugins: [{name, policy: SPEC}]`` puts
it in every table, statistic and figure under ``name``, as a heuristic is (it needs no
training: its runs are the evaluation episodes). A learned plug-in adds ``train:
'package.module:function'`` and is trained on the learners' protocol first
(runner/plugin_training.py); its class is then built with its training folder.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path
from typing import Any


def is_plugin(method: str) -> bool:
    """Whether a ``--method`` names a plug-in (``module:Class``) rather than a suite method."""
    return ":" in method


def import_target(spec: str, what: str = "--method") -> tuple[Any, str]:
    """The module ``spec`` (``package.module:attr`` or ``path/to/file.py:attr``) names, and ``attr``."""
    target, _, attr = spec.rpartition(":")
    if not target or not attr:
        raise ValueError(f"{what} {spec!r}: a plug-in is given as package.module:Name or path/to/file.py:Name")
    try:
        if target.endswith(".py"):
            path = Path(target)
            if not path.is_file():
                raise ValueError(f"{what} {spec}: {path}: no such file")
            folder = str(path.resolve().parent)  # a plug-in's own folder is importable (its helper modules)
            if folder not in sys.path:
                sys.path.insert(0, folder)
            name = f"auv_plugin_{path.stem}"
            if name in sys.modules and getattr(sys.modules[name], "__file__", None) == str(path.resolve()):
                return sys.modules[name], attr  # one module per file, shared by its train and policy
            module_spec = importlib.util.spec_from_file_location(name, path.resolve())
            module = importlib.util.module_from_spec(module_spec)
            sys.modules[name] = module
            module_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(target)
    except ImportError as err:
        raise ValueError(f"{what} {spec}: cannot import {target!r} ({err})") from None
    return module, attr


def resolve(spec: str, what: str = "--method", kind: str = "class") -> Any:
    """The class (or, ``kind="function"``, the function) ``spec`` names, imported now: a missing
    module, file or name is refused in one line before anything runs."""
    module, attr = import_target(spec, what)
    target = spec.rpartition(":")[0]
    obj = getattr(module, attr, None)
    if obj is None:
        raise ValueError(f"{what} {spec}: {target!r} has no {attr!r}")
    if kind == "class" and not isinstance(obj, type):
        raise ValueError(f"{what} {spec}: {attr!r} is not a class (a policy is a class with reset and act)")
    if kind == "function" and not callable(obj):
        raise ValueError(f"{what} {spec}: {attr!r} is not a function of {target!r}")
    return obj


def load_plugin(spec: str, folder: str | Path | None = None) -> Any:
    """An instance of the plug-in class ``spec`` names, checked for the policy protocol: built
    with no arguments, or, for a learned plug-in, with its training folder (``Class(folder)``)."""
    module, attr = import_target(spec)
    target = spec.rpartition(":")[0]
    cls = getattr(module, attr, None)
    if cls is None:
        raise ValueError(f"--method {spec}: {target!r} has no {attr!r}")
    try:
        policy = cls() if folder is None else cls(Path(folder))
    except TypeError as err:
        takes = "no arguments" if folder is None else "its training folder as its one argument"
        raise ValueError(f"--method {spec}: the class must be constructible with {takes} ({err})") from None
    missing = [m for m in ("reset", "act") if not callable(getattr(policy, m, None))]
    if missing:
        raise ValueError(f"--method {spec}: the policy lacks {missing} (the protocol: reset(env, seed), act(obs))")
    return policy
