"""How the learner runs, apart from what it learns: the speed knobs.

Each key here changes how fast an update runs, not the method: the same parameters and the
same function (perf/README.md measures each). They ride in the same ``learner:`` block of a
config and the same ``--learner key=value`` flags as :class:`~algorithms.config.LearnerConfig`'s
keys; :func:`split_learner_keys` parts the two at the edge. One caveat is measured: on some
CPU kinds ``conv_apart`` rounds differently from one grouped call (docs/performance.md), so a
run is bit-reproducible only at its own speed settings, which its provenance records.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import fieldspec
from fieldspec import spec


@dataclass(frozen=True)
class SpeedConfig(fieldspec.Config):
    """The learner's speed knobs (each the same function; perf/README.md)."""

    device: str = spec("cpu", "torch device: cpu, or cuda when asked and available", enum=("cpu", "cuda"))
    channels_last: bool = spec(True, "channels-last memory for the batched convolutions", source="ours")
    conv_apart: bool = spec(True, "each agent's convolutions as their own ungrouped calls, not one grouped call",
                            source="ours")
    compile_pooling: bool = spec(True, "torch.compile pooling, ReLU and flatten where no gradient is needed "
                                       "(exact operations)", source="ours")
    keep_freed_memory: bool = spec(True, "glibc keeps freed large blocks for reuse (process-wide)", source="ours")
    forward_chunk: int = spec(6144, "samples over all agents in one chunk of the target-actor pass", source="ours",
                              minimum=1)


SPEED_KEYS = frozenset(f.name for f in dataclasses.fields(SpeedConfig))
# LearnerConfig keys of earlier releases whose options lost their studies (studies/speed/,
# studies/learning/; the tag pre-compact-core, commit 2c6b480, keeps their code): a file that holds one at its
# old default loads, one that set it otherwise is refused by name.
RETIRED_KEYS: dict[str, Any] = {"shared_minibatch": False, "final_layer_init": 0.0, "critic_obs": "all",
                                "critic_obs_width": 16, "pose_input": "planes"}


def split_learner_keys(mapping: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """A ``learner:`` mapping as (LearnerConfig's keys, SpeedConfig's keys)."""
    learner = {k: v for k, v in mapping.items() if k not in SPEED_KEYS}
    speed = {k: v for k, v in mapping.items() if k in SPEED_KEYS}
    return learner, speed


def without_retired(mapping: Mapping[str, Any], where: str) -> dict[str, Any]:
    """A stored learner mapping without the retired keys it holds at their old defaults."""
    out = dict(mapping)
    for key, default in RETIRED_KEYS.items():
        if key in out:
            if out[key] != default:
                raise ValueError(f"{where}: learner key {key}={out[key]!r} is an option this release no longer has "
                                 f"(the tag pre-compact-core, commit 2c6b480, has it); it can be read only at {default!r}")
            del out[key]
    return out
