"""Write or check a result folder's manifest of SHA-256 hashes (runner/manifest.py).

    python -m tools.manifest write reports/default      # what the pipeline's last job does
    python -m tools.manifest check reports/reference/default studies/headline/report

A folder that is read as a result (a committed reference, a carried budget report, a study's
report) is read only with its manifest; after adding a file to one by hand (a marl-eval check's
figures), write its manifest again.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from runner import manifest


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m tools.manifest", description=__doc__.splitlines()[0])
    ap.add_argument("action", choices=("write", "check"))
    ap.add_argument("folders", nargs="+", type=Path)
    args = ap.parse_args(argv)
    for folder in args.folders:
        if not folder.is_dir():
            raise SystemExit(f"{folder}: no such folder")
        if args.action == "write":
            manifest.write(folder)
            print(f"{folder}/{manifest.NAME}: {len(manifest.verify(folder)['files'])} files hashed")
        else:
            print(f"{folder}: {len(manifest.verify(folder)['files'])} files, every hash as written")


if __name__ == "__main__":
    main()
