"""The suite computes the same bits as when the identity record was made (tests/data/identity.json):
the env's digest and a short training run of each learner, on this CPU kind. A refactor that
changes either computes something else; record anew only with a change meant to (and a new
env version where the env's own digest moves).

A machine whose kind (runner.cpu_kind: a fingerprint of the bits its kernels compute) has no
entry skips these tests; ``auv-bench identity --record tests/data/identity.json`` on the code
before a change records one. Under ``AUV_NUMERICS=portable`` an x86-64 machine with AVX2 computes
the AVX2 kind's bits, so the last test checks that entry in a child process on any such machine."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from runner import identity

RECORD = json.loads((Path(__file__).parent / "data" / "identity.json").read_text())
ENTRY = identity.recorded_entry(RECORD)
needs_record = pytest.mark.skipif(
    ENTRY is None, reason=f"no identity record for CPU kind {identity.cpu_kind()!r}: float kernels differ between "
    "kinds; record one with `auv-bench identity --record tests/data/identity.json` on the code before a change")


def recorded(name: str) -> str:
    return ENTRY[name]


@needs_record
def test_env_digest_is_the_recorded_one_for_v2_and_v1():
    from benchmark.digest import env_digest

    assert env_digest() == recorded("env")
    assert env_digest(common={"target_reflection": "rounding"}) == recorded("env_v1")


@needs_record
@pytest.mark.parametrize("method", identity.METHODS)
def test_a_short_training_run_gives_the_recorded_weights_and_curve(method):
    assert identity.learner_digest(method) == recorded(f"learner_{method}")


@needs_record
@pytest.mark.parametrize("name", sorted(identity.VARIANTS))
def test_the_headline_studys_other_arms_train_as_recorded(name):
    method, env, learner = identity.VARIANTS[name]
    assert identity.learner_digest(method, env, **learner) == recorded(f"learner_{name}")


PORTABLE_CHECK = """
import json, sys
from runner import identity
from benchmark.digest import env_digest
out = {"key": identity.record_key(), "kind": identity.cpu_kind(), "env": env_digest(),
       "learner_maddpg": identity.learner_digest("maddpg"), "learner_cmaddpg": identity.learner_digest("cmaddpg")}
print(json.dumps(out))
"""


@pytest.mark.skipif(sys.platform != "linux" or "avx2" not in Path("/proc/cpuinfo").read_text(),
                    reason="the portable setting is the kernels of an x86-64 machine with AVX2")
def test_portable_numerics_compute_a_recorded_kinds_bits():
    env = {**os.environ, "AUV_NUMERICS": "portable"}
    out = subprocess.run([sys.executable, "-c", PORTABLE_CHECK], env=env, capture_output=True, text=True, check=True)
    got = json.loads(out.stdout.splitlines()[-1])
    entry = RECORD["kinds"].get(got["key"])
    if entry is None:
        pytest.skip(f"under AUV_NUMERICS=portable this machine is of kind {got['kind']!r}, which has no record")
    assert {k: got[k] for k in ("env", "learner_maddpg", "learner_cmaddpg")} == {
        k: entry[k] for k in ("env", "learner_maddpg", "learner_cmaddpg")}
