"""The suite computes the same bits as when the identity record was made (tests/data/identity.json):
the env's digest and a short training run of each learner, on this CPU kind. A refactor that
changes either computes something else; record anew only with a change meant to (and a new
env version where the env's own digest moves)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from runner import identity

RECORD = json.loads((Path(__file__).parent / "data" / "identity.json").read_text())
KIND = identity.cpu_kind()
pytestmark = pytest.mark.skipif(KIND not in RECORD["kinds"], reason=f"no identity record for CPU kind {KIND!r}: "
                                "float kernels differ between kinds (auv-bench identity --record on the old code)")


def recorded(name: str) -> str:
    return RECORD["kinds"][KIND][name]


def test_env_digest_is_the_recorded_one_for_v2_and_v1():
    from benchmark.digest import env_digest

    assert env_digest() == recorded("env")
    assert env_digest(common={"target_reflection": "rounding"}) == recorded("env_v1")


@pytest.mark.parametrize("method", identity.METHODS)
def test_a_short_training_run_gives_the_recorded_weights_and_curve(method):
    assert identity.learner_digest(method) == recorded(f"learner_{method}")


@pytest.mark.parametrize("name", sorted(identity.VARIANTS))
def test_the_headline_studys_other_arms_train_as_recorded(name):
    method, env, learner = identity.VARIANTS[name]
    assert identity.learner_digest(method, env, **learner) == recorded(f"learner_{name}")
