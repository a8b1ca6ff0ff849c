"""Print the env's digest (:func:`benchmark.digest.env_digest`), to check that a change to the
step is bit-identical: the same digest before and after it, on one CPU kind.

Usage: ``python -m tools.env_digest [--env KEY=VALUE ...]``; ``--env target_reflection=rounding``
gives v1's task's digest.
"""

from __future__ import annotations

import argparse

import yaml

from benchmark.digest import env_digest


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", action="append", default=[], metavar="KEY=VALUE",
                        help="an EnvConfig key set in every scenario (repeatable), e.g. target_reflection=rounding")
    args = parser.parse_args()
    print(env_digest(common={k: yaml.safe_load(v) for k, v in (item.split("=", 1) for item in args.env)}))


if __name__ == "__main__":
    main()
