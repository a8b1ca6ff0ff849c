"""Hashes written when a result folder is made, checked when it is read.

A folder of results that is carried into another run, compared against, or read into a
report (a committed reference report, a budget study's committed report, a study's stored run)
holds a ``MANIFEST.json``: the SHA-256 of every file in it, written last, so a folder without
one is not a result. :func:`verify` refuses, in one line naming the file, a listed file that is
missing or does not match its hash, a file the manifest does not list, and a manifest cut short;
the caller reads only what it lists.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

NAME = "MANIFEST.json"


class ManifestError(SystemExit):
    """A result folder that is not what its manifest hashed (a one-line SystemExit)."""


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file() and p.name != NAME)


def write(folder: str | Path, extra: dict[str, Any] | None = None) -> Path:
    """Hash every file under ``folder`` (its subfolders too) into its manifest, written last and atomically."""
    from runner.files import atomic_write_bytes

    folder = Path(folder)
    files = {p.relative_to(folder).as_posix(): sha256(p) for p in _files(folder)}
    body = {**(extra or {}), "files": files}
    return atomic_write_bytes(folder / NAME, (json.dumps(body, indent=1, sort_keys=True) + "\n").encode())


def verify(folder: str | Path, what: str = "result folder") -> dict[str, Any]:
    """The folder's manifest, after checking every hash and that it lists every file."""
    folder = Path(folder)
    path = folder / NAME
    if not path.is_file():
        raise ManifestError(f"{path}: missing; a {what} is read only with the manifest of hashes it was written "
                            "with (python -m tools.manifest write FOLDER hashes a committed one)")
    try:
        manifest = json.loads(path.read_text())
        files = manifest["files"]
        if not isinstance(files, dict):
            raise TypeError("files")
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ManifestError(f"{path}: not a whole manifest ({type(err).__name__}); a {what} is never read without "
                            "one") from None
    for name, digest in files.items():
        if not (folder / name).is_file() or sha256(folder / name) != digest:
            raise ManifestError(f"{folder / name}: missing or not the file its {NAME} hashed; a {what} is never "
                                "read or recomputed over as it is")
    unlisted = [p for p in _files(folder) if p.relative_to(folder).as_posix() not in files]
    if unlisted:
        raise ManifestError(f"{unlisted[0]}: in a {what} but not in its {NAME}; only the files it hashed are results")
    return manifest
