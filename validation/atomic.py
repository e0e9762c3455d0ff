"""Atomic file writes: a temporary file in the target's folder, then ``os.replace``.

A reader (the report builder, a concurrent ``reproduce``) sees either the old file or the new one,
never a half-written one. ``atomic_write_json`` uses ``taichi_isph.io.atomic_write_json`` when the
engine provides one, so there is one convention across the project.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_MODE = 0o666 & ~_umask()  # what open() would give; mkstemp alone makes 0600


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, _MODE)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def _engine_writer():
    try:
        from taichi_isph.io import atomic_write_json as writer  # optional; the engine may not have it
    except Exception:  # noqa: BLE001 - absent or mid-edit engine: use ours
        return None
    return writer


def atomic_write_json(path: str | os.PathLike, data) -> Path:
    """Write ``data`` (plain JSON types) as indented JSON, atomically. Serialises first, so a
    non-serialisable object leaves the previous file untouched."""
    text = json.dumps(data, indent=2, sort_keys=False) + "\n"
    writer = _engine_writer()
    if writer is not None:
        try:
            writer(Path(path), data)
            os.chmod(path, _MODE)
            return Path(path)
        except TypeError:  # a different signature: fall back to ours
            pass
    return atomic_write_text(path, text)
