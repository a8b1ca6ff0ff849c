"""Atomic writes, so that nothing half-written is ever read as a result or checkpoint."""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import pickle
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

# /2: the batched networks flatten CNN features in (h, w, C) order, so the first layer of a
# /1 file's heads would silently read permuted features; /3: observations may carry pose
# planes and the CNN critic reads them, so /2 heads have other shapes; /4: a content hash
# and a body that loads without running code (see MAGIC); /5: a learner may hold several
# seeds (per-seed replays, RNG streams and curves); older files are refused
CHECKPOINT_FORMAT = "auv-search-checkpoint/5"
LOG_KEYS = frozenset({"curve", "curves"})  # checkpoint entries that are logs, not state


class CheckpointError(RuntimeError):
    """A checkpoint that is missing its marker, truncated, corrupt or holds non-finite numbers."""


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write to a temp file in the same folder, fsync it, then rename over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException as err:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(err, OSError) and err.filename is None:  # a failed write (a full disk) names no file
            raise OSError(err.errno, err.strerror, str(path)) from None
        raise
    return path


def remove_stale_temporaries(path: str | Path) -> list[Path]:
    """Remove the temporaries an interrupted :func:`atomic_write_bytes` of ``path`` left
    behind (a SIGKILL between the write and the rename); call it only while holding the
    folder's :class:`OutputLock`, so no live writer of the same file is racing."""
    path = Path(path)
    stale = list(path.parent.glob(f".{path.name}.*.tmp")) if path.parent.is_dir() else []
    for tmp in stale:
        tmp.unlink(missing_ok=True)
    return stale


class OutputLock:
    """One run owns an output folder: a lock file holding the owner's host, pid and run,
    created exclusively, removed on exit. A lock whose process is gone (same host) is stale
    and taken over; a live one is refused. The folder's ``run.json`` names the run whose
    results it holds, and a different run (another method or seed) is refused too."""

    NAME = ".lock"
    RUN = "run.json"

    def __init__(self, folder: str | Path, run: dict, flag: str = "--out"):
        self.folder, self.run, self.flag = Path(folder), run, flag
        self.path = self.folder / self.NAME
        self.held = False

    def _holder(self) -> dict | None:
        try:
            return json.loads(self.path.read_text())
        except (OSError, ValueError):
            return None

    def acquire(self) -> "OutputLock":
        import socket

        me = {"host": socket.gethostname(), "pid": os.getpid(), "run": self.run}
        owner = self.folder / self.RUN
        if owner.is_file():
            try:
                previous = json.loads(owner.read_text())
            except (OSError, ValueError):
                previous = None
            if previous is not None and previous != self.run:
                raise ValueError(f"{self.flag} {self.folder}: holds the results of another run ({_describe(previous)}"
                                 f"), not of this one ({_describe(self.run)}); choose another folder or remove it")
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                holder = self._holder()
                if holder is not None and holder.get("host") == me["host"] and _alive(holder.get("pid")):
                    raise ValueError(f"{self.flag} {self.folder}: in use by another run (pid {holder['pid']}, "
                                     f"{_describe(holder.get('run', {}))}); wait for it, or choose another "
                                     "folder") from None
                if holder is not None and holder.get("host") != me["host"]:
                    raise ValueError(f"{self.flag} {self.folder}: locked by a run on host {holder.get('host')} "
                                     f"(pid {holder.get('pid')}); if that run is gone, remove {self.path}") from None
                self.path.unlink(missing_ok=True)  # stale: its process is gone
                continue
            with os.fdopen(fd, "w") as f:
                json.dump(me, f)
            self.held = True
            try:
                write_json(owner, self.run)
            except BaseException:
                self.release()
                raise
            return self
        raise ValueError(f"{self.flag} {self.folder}: could not take the lock {self.path}")

    def release(self) -> None:
        if self.held:
            holder = self._holder()
            if holder is None or holder.get("pid") == os.getpid():
                self.path.unlink(missing_ok=True)
            self.held = False

    def __enter__(self) -> "OutputLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _alive(pid: Any) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def _describe(run: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in run.items())


def run_key(identity: dict) -> str:
    """A short content hash of a run's identity (method, seed, resolved configs), so each
    distinct run has its own checkpoint file and a changed one starts afresh."""
    text = json.dumps(identity, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def write_json(path: str | Path, obj: Any) -> Path:
    return atomic_write_bytes(path, (json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n").encode())


class TableError(ValueError):
    """A result table that is not whole: refused in one line naming the file and the line."""


def read_table(path: str | Path) -> pd.DataFrame:
    """A result table the suite wrote (:func:`write_table`), read only when it is whole: its last
    line ends, and every row has the header's number of fields. A row cut mid-line (a copy cut
    short, a disk full) would otherwise load with its missing fields as NaN, or a cut number as
    another number; it is refused instead, naming the file and the line."""
    import csv
    import gzip

    path = Path(path)
    try:
        data = path.read_bytes()
        text = (gzip.decompress(data) if path.suffix == ".gz" else data).decode()
    except (OSError, EOFError, gzip.BadGzipFile, UnicodeDecodeError) as err:
        raise TableError(f"{path}: unreadable ({type(err).__name__}: {err}); a result table is never read in part") \
            from None
    if not text:
        raise TableError(f"{path}: empty; a result table has at least its header")
    lines = text.split("\n")
    if lines[-1] != "":
        raise TableError(f"{path}:{len(lines)}: the last line is cut (no end of line); the file is not whole")
    width = None
    for number, row in enumerate(csv.reader(io.StringIO(text)), start=1):
        if width is None:
            width = len(row)
        elif len(row) != width:
            raise TableError(f"{path}:{number}: {len(row)} fields where the header has {width}; the row is cut or "
                             "not the table's")
    return pd.read_csv(io.StringIO(text))


def write_table(path: str | Path, df: pd.DataFrame) -> Path:
    """A tidy table as CSV (gzip when the name ends in .gz), written atomically."""
    path = Path(path)
    buf = io.BytesIO()
    # gzip's header holds a time stamp unless told otherwise: mtime 0 keeps reruns byte-identical
    df.to_csv(buf, index=False, compression={"method": "gzip", "mtime": 0} if path.suffix == ".gz" else None)
    return atomic_write_bytes(path, buf.getvalue())


# A checkpoint file: this marker line, the SHA-256 of the body in hex and a newline, then
# the body, a torch.save of tensors and plain data only (numpy arrays travel as tensors).
# Loading checks the hash first and unpickles with weights_only=True, so a file can neither
# be silently corrupted nor run code.
MAGIC = b"auv-search-checkpoint\n"
_NDARRAY = "__ndarray__"


def _to_plain(obj: Any) -> Any:
    """numpy arrays and scalars to tensors and Python numbers, recursively."""
    if isinstance(obj, np.ndarray):
        return {_NDARRAY: torch.from_numpy(np.ascontiguousarray(obj))}
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, dict):
        return {k: _to_plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(_to_plain(v) for v in obj)
    return obj


def _from_plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        if set(obj) == {_NDARRAY}:
            return obj[_NDARRAY].numpy()
        return {k: _from_plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(_from_plain(v) for v in obj)
    return obj


def save_checkpoint(path: str | Path, payload: dict) -> Path:
    buf = io.BytesIO()
    torch.save(_to_plain({"format": CHECKPOINT_FORMAT, **payload}), buf)
    body = buf.getvalue()
    return atomic_write_bytes(path, MAGIC + hashlib.sha256(body).hexdigest().encode() + b"\n" + body)


def _found_format(data: bytes) -> Any:
    """The format marker of a file without the header (older code, or not ours), read safely."""
    try:
        old = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception:  # noqa: BLE001 - anything unreadable under the safe loader
        return None
    return old.get("format") if isinstance(old, dict) else None


def _check_finite(obj: Any, where: str) -> None:
    if isinstance(obj, torch.Tensor):
        if obj.is_floating_point() and not torch.isfinite(obj).all():
            raise CheckpointError(f"non-finite values in {where}")
    elif isinstance(obj, np.ndarray):
        if np.issubdtype(obj.dtype, np.floating) and not np.isfinite(obj).all():
            raise CheckpointError(f"non-finite values in {where}")
    elif isinstance(obj, float):
        if not math.isfinite(obj):
            raise CheckpointError(f"non-finite value at {where}")
    elif isinstance(obj, dict):
        for k, v in obj.items():
            _check_finite(v, f"{where}.{k}")
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _check_finite(v, f"{where}[{i}]")


def load_checkpoint(path: str | Path) -> dict:
    """Load and fully validate a checkpoint before anything uses it."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such file (train first, or check the path)")
    data = path.read_bytes()
    if not data.startswith(MAGIC):
        found = _found_format(data)
        if found is None and data[:2] != b"PK":  # torch.save files are zip archives
            raise CheckpointError(f"checkpoint {path} is unreadable (truncated or corrupt, or not a checkpoint)")
        raise CheckpointError(f"checkpoint {path} is not a {CHECKPOINT_FORMAT} file (found {found!r}; "
                              "files of another format come from other code: train again)")
    digest, _, body = data[len(MAGIC):].partition(b"\n")
    if hashlib.sha256(body).hexdigest().encode() != digest:
        raise CheckpointError(f"checkpoint {path} is unreadable (truncated or corrupt: its content hash does "
                              "not match); train again or restore the file")
    try:
        payload = _from_plain(torch.load(io.BytesIO(body), map_location="cpu", weights_only=True))
    except pickle.UnpicklingError:
        raise CheckpointError(f"checkpoint {path} is refused: it holds code or objects this suite never writes "
                              "(only tensors and plain data)") from None
    except Exception as err:  # noqa: BLE001 - a body that hashes right yet does not load
        raise CheckpointError(f"checkpoint {path} is unreadable: {err}") from err
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        found = payload.get("format") if isinstance(payload, dict) else None
        raise CheckpointError(f"checkpoint {path} is not a {CHECKPOINT_FORMAT} file (found {found!r}; "
                              "files of another format come from other code: train again)")
    # numbers that must be finite: everything but logs, whose NaN means "not defined yet"
    _check_finite({k: v for k, v in payload.items() if k not in LOG_KEYS}, path.name)
    return payload
