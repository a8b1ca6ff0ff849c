"""The numerics setting: which float kernels numpy and torch may run, set before either loads.

``native`` (the default) lets each library pick the fastest kernels of the machine, so results are
bit-identical only on one CPU kind (:mod:`runner.cpu_kind`). ``portable`` caps every library at the
kernels of an x86-64 machine with AVX2 (torch's dispatch and oneDNN at AVX2, numpy's SIMD without
its AVX-512 targets, OpenBLAS's Haswell core, MKL at AVX2), so an AVX-512 machine computes the
AVX2 kind's bits: the setting for a study meant to be retraced on any machine, at some cost in
speed (docs/reproducibility.md). It is read from ``AUV_NUMERICS`` when the ``runner`` package
loads, which is before numpy or torch for every command of the project; this module imports
neither.
"""

from __future__ import annotations

import os
import sys

SETTINGS = ("native", "portable")
VARIABLE = "AUV_NUMERICS"
PORTABLE = {"ATEN_CPU_CAPABILITY": "avx2", "ONEDNN_MAX_CPU_ISA": "AVX2",
            "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR", "OPENBLAS_CORETYPE": "Haswell",
            "MKL_ENABLE_INSTRUCTIONS": "AVX2"}


def current() -> str:
    """The setting asked for by ``AUV_NUMERICS`` ('native' when unset)."""
    setting = os.environ.get(VARIABLE, "native") or "native"
    if setting not in SETTINGS:
        raise SystemExit(f"{VARIABLE}: one of {', '.join(SETTINGS)}; got {setting!r}")
    return setting


def in_force() -> bool:
    """Whether the kernels this process loaded are those the setting asks for."""
    return current() == "native" or all(os.environ.get(k) == v for k, v in PORTABLE.items())


def apply() -> None:
    """Put the setting's variables in the environment before numpy and torch load; refuse, in one
    line, a process where they already loaded with other kernels."""
    if current() == "native" or in_force():
        return
    loaded = [m for m in ("numpy", "torch") if m in sys.modules]
    if loaded:
        raise SystemExit(f"{VARIABLE}=portable was set after {' and '.join(loaded)} loaded: set it before Python "
                         f"starts (export {VARIABLE}=portable), or import runner first")
    os.environ.update(PORTABLE)


def reexec_with(setting: str) -> None:
    """Run this command again under ``setting`` (the ``--numerics`` flag): numpy and torch have
    loaded by the time a flag is read, so the process starts anew with the variable set. 'native'
    asks for nothing: the machine's own kernels, as the environment leaves them."""
    if setting not in SETTINGS:
        raise SystemExit(f"--numerics: one of {', '.join(SETTINGS)}; got {setting!r}")
    if setting == "native" or (current() == setting and in_force()):
        return
    os.execve(sys.executable, [sys.executable, *sys.orig_argv[1:]], {**os.environ, VARIABLE: setting, **PORTABLE})
