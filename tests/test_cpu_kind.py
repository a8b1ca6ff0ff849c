"""The CPU kind moves exactly when the bits move: on this machine, under settings that change
which kernels numpy, OpenBLAS, torch and oneDNN run, two settings give one kind if and only if
they give the same env digest and the same learner digests (runner.cpu_kind)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

from runner import cpu_kind, numerics_setting

# each changes one library's kernels where the machine has the faster ones (and nothing where not)
SETTINGS = {
    "as it is": {},
    "numpy without AVX-512": {"NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"},
    "numpy without AVX512_ICL": {"NPY_DISABLE_CPU_FEATURES": "AVX512_ICL"},
    "torch at AVX2": {"ATEN_CPU_CAPABILITY": "avx2"},
    "oneDNN at AVX2": {"ONEDNN_MAX_CPU_ISA": "AVX2"},
    "portable": {"AUV_NUMERICS": "portable"},
}
CHILD = """
import json
from runner import cpu_kind, identity
from benchmark.digest import env_digest
print(json.dumps({"kind": cpu_kind.fingerprint(), "bits": [env_digest(), identity.learner_digest("maddpg"),
                  identity.learner_digest("cmaddpg", episodes=2, eval_interval=1)]}))
"""


def _child(extra: dict[str, str]) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "AUV_NUMERICS"} | extra
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.splitlines()[-1])


@pytest.mark.skipif(sys.platform != "linux", reason="the settings are x86-64 Linux kernels' switches")
def test_same_kind_if_and_only_if_same_env_and_learner_digests():
    with ThreadPoolExecutor(2) as pool:
        got = dict(zip(SETTINGS, pool.map(_child, SETTINGS.values())))
    for a in SETTINGS:
        for b in SETTINGS:
            same_kind, same_bits = got[a]["kind"] == got[b]["kind"], got[a]["bits"] == got[b]["bits"]
            assert same_kind == same_bits, (a, b, got[a], got[b])


def test_a_kind_reads_as_label_then_fingerprint():
    kind = cpu_kind.cpu_kind()
    assert cpu_kind.fingerprint_of(kind) == cpu_kind.fingerprint() and len(cpu_kind.fingerprint()) == 12
    assert kind.startswith(cpu_kind.label())
    assert cpu_kind.fingerprint_of("AMD EPYC (AVX512)") == ""  # an older, label-only kind


def test_provenance_names_the_kind_and_the_setting():
    from runner.provenance import numerics

    record = numerics()
    assert record["cpu_kind"] == cpu_kind.cpu_kind() and record["fingerprint"] == cpu_kind.fingerprint()
    assert record["setting"] == numerics_setting.current()


def test_the_portable_setting_is_refused_in_one_line_once_numpy_has_loaded(monkeypatch):
    monkeypatch.setenv("AUV_NUMERICS", "portable")
    for key in numerics_setting.PORTABLE:
        monkeypatch.delenv(key, raising=False)
    with pytest.raises(SystemExit, match="set it before Python starts"):
        numerics_setting.apply()
    monkeypatch.setenv("AUV_NUMERICS", "fast")
    with pytest.raises(SystemExit, match="AUV_NUMERICS: one of native, portable; got 'fast'"):
        numerics_setting.current()


def test_the_portable_setting_reaches_a_child_before_numpy_loads():
    env = {**os.environ, "AUV_NUMERICS": "portable"}
    code = ("import runner, os, numpy, json; from runner.provenance import numerics; "
            "print(json.dumps([os.environ['ATEN_CPU_CAPABILITY'], numerics()['setting']]))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == ["avx2", "portable"]


def test_fingerprinting_leaves_the_runs_random_stream_as_it_was():
    """A run's provenance fingerprints the CPU kind the first time it is asked, inside the run: the
    probes' layers once drew their init from torch's global generator, so the first PS-PPO run
    of a process trained on another stream than every later one."""
    import hashlib

    import torch

    from runner import cpu_kind

    torch.manual_seed(123)
    expected = torch.rand(4)
    torch.manual_seed(123)
    cpu_kind._torch_probes(hashlib.sha256())
    assert torch.equal(torch.rand(4), expected)
