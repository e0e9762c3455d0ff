"""Output and restart: VTU/PVD frames for ParaView (via meshio) and ``.npz`` checkpoints.

Pure NumPy + meshio, no Taichi: the simulation copies its fields to NumPy (``field.to_numpy()``) and
hands them here. Every file is written *atomically*: into a temporary file in the same folder, flushed
and ``fsync``-ed, then moved over the target with ``os.replace``. A crash (or a full disk) mid-write
therefore leaves either the previous complete file or the new complete file, never a torn one, which
is what a restart needs.

* :func:`write_vtu` — one frame: particles as VTK vertex cells with point data; 2D positions are padded
  with z = 0 and 2-component vectors with a zero third component, so ParaView shows them as vectors.
* :class:`PvdSeries` — a time series ``<name>_<k:05d>.vtu`` plus the collection file ``<name>.pvd``,
  rewritten after every frame; reopening a folder continues the series (a restarted run appends).
* :func:`save_checkpoint` / :func:`load_checkpoint` — arrays plus a JSON ``meta`` dict in one ``.npz``;
  no pickle is involved, and floats in ``meta`` round-trip bit-exactly (``json`` writes ``repr``).
"""

from __future__ import annotations

import contextlib
import io as _io
import json
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, NamedTuple
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "atomic_write_json",
    "write_vtu",
    "PvdFrame",
    "PvdSeries",
    "save_checkpoint",
    "load_checkpoint",
]

_META_KEY = "meta_json"


# --------------------------------------------------------------------------------------------------
# atomic writes
# --------------------------------------------------------------------------------------------------
def _fsync_dir(directory: Path) -> None:
    """Make the rename itself durable (POSIX); a no-op where directories cannot be opened."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _current_umask() -> int:
    """The process umask, read without changing it (Linux: /proc); 0o022 where it cannot be read."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    return 0o022


@contextlib.contextmanager
def _atomic_target(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success fsync it and ``os.replace`` it onto ``path``.

    On any exception the temporary file is removed and ``path`` is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        # mkstemp makes the file 0600; give it the mode an ordinary open() would (or keep the target's)
        mode = path.stat().st_mode & 0o777 if path.exists() else 0o666 & ~_current_umask()
        os.chmod(tmp, mode)
        yield tmp
        with open(tmp, "rb+") as f:  # the writer may have closed its own handle: sync the data now
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(path.parent)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temp file in the same folder, fsync, ``os.replace``)."""
    with _atomic_target(path) as tmp, open(tmp, "wb") as f:
        f.write(data)
        f.flush()


def atomic_write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode(encoding))


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"object of type {type(obj).__name__} is not JSON serialisable")


def _dumps(obj: Any, indent: int | None = None) -> str:
    # json writes floats with repr(), the shortest string that round-trips exactly; NaN/inf are allowed.
    return json.dumps(obj, indent=indent, sort_keys=False, default=_json_default)


def atomic_write_json(path: str | os.PathLike, obj: Any, indent: int | None = 2) -> None:
    """Write ``obj`` as JSON atomically (NumPy scalars and arrays are converted to Python values)."""
    atomic_write_text(path, _dumps(obj, indent=indent) + "\n")


# --------------------------------------------------------------------------------------------------
# VTU frames and the PVD collection
# --------------------------------------------------------------------------------------------------
def _as_vtk_array(name: str, values: np.ndarray, n: int) -> np.ndarray:
    a = np.asarray(values)
    if a.shape[:1] != (n,) or a.ndim > 2:
        raise ValueError(f"point_data[{name!r}] has shape {a.shape}; allowed: ({n},) or ({n}, k)")
    if a.dtype == bool:
        a = a.astype(np.uint8)
    if a.dtype.kind not in "iuf":
        raise ValueError(f"point_data[{name!r}] has dtype {a.dtype}; allowed: bool, integer or float")
    if a.ndim == 2 and a.shape[1] == 2:  # 2D vector -> 3 components, so ParaView treats it as a vector
        a = np.concatenate([a, np.zeros((n, 1), dtype=a.dtype)], axis=1)
    return np.ascontiguousarray(a)


def write_vtu(
    path: str | os.PathLike,
    points: np.ndarray,
    point_data: Mapping[str, np.ndarray] | None = None,
) -> None:
    """Write particles as a VTU file of vertex cells, atomically.

    ``points`` is (n, 2) or (n, 3); 2D points get z = 0. Every ``point_data`` value has n rows: scalars
    (n,) or (n, k) arrays; (n, 2) vectors are padded to (n, 3). Booleans are stored as uint8.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"points has shape {pts.shape}; allowed: (n, 2) or (n, 3)")
    n = pts.shape[0]
    if pts.shape[1] == 2:
        pts = np.concatenate([pts, np.zeros((n, 1))], axis=1)
    data = {name: _as_vtk_array(name, v, n) for name, v in (point_data or {}).items()}
    cells = [meshio.CellBlock("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))]
    mesh = meshio.Mesh(np.ascontiguousarray(pts), cells, point_data=data)
    with _atomic_target(path, suffix=".vtu") as tmp:
        meshio.write(tmp, mesh, file_format="vtu")


class PvdFrame(NamedTuple):
    """One entry of a PVD collection: simulation time and the VTU file name relative to the pvd."""

    time: float
    file: str


class PvdSeries:
    """A ParaView time series: ``<directory>/<name>_<k:05d>.vtu`` frames and ``<name>.pvd``.

    The pvd is rewritten (atomically) after each frame, so it always lists exactly the frames on disk and
    can be opened while the run is going. Opening a folder that already holds ``<name>.pvd`` continues
    the series from its last frame; :meth:`truncate` drops frames later than a restart time first.
    """

    def __init__(self, directory: str | os.PathLike, name: str):
        if not name or any(c in name for c in "/\\"):
            raise ValueError(f"series name {name!r} not allowed; allowed: a non-empty file stem")
        self.directory = Path(directory)
        self.name = name
        self.directory.mkdir(parents=True, exist_ok=True)
        self.frames: list[PvdFrame] = self._read_pvd() if self.pvd_path.exists() else []

    @property
    def pvd_path(self) -> Path:
        return self.directory / f"{self.name}.pvd"

    def _read_pvd(self) -> list[PvdFrame]:
        root = ET.parse(self.pvd_path).getroot()
        return [
            PvdFrame(float(ds.attrib["timestep"]), ds.attrib["file"]) for ds in root.iter("DataSet")
        ]

    def _write_pvd(self, frames: list[PvdFrame]) -> None:
        lines = [
            '<?xml version="1.0"?>',
            '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
            "  <Collection>",
        ]
        for fr in frames:
            lines.append(f'    <DataSet timestep="{fr.time!r}" group="" part="0" file={quoteattr(fr.file)}/>')
        lines += ["  </Collection>", "</VTKFile>", ""]
        atomic_write_text(self.pvd_path, "\n".join(lines))

    def add(self, t: float, points: np.ndarray, point_data: Mapping[str, np.ndarray] | None = None) -> Path:
        """Write the next frame at time ``t`` and update the pvd; returns the VTU path."""
        t = float(t)
        if self.frames and t < self.frames[-1].time:
            raise ValueError(
                f"frame time t={t!r} not allowed; allowed: t >= {self.frames[-1].time!r} (last frame); "
                "call truncate(t) first when restarting from an earlier checkpoint"
            )
        file = f"{self.name}_{len(self.frames):05d}.vtu"
        path = self.directory / file
        write_vtu(path, points, point_data)  # the frame first: the pvd never lists a missing file
        frames = [*self.frames, PvdFrame(t, file)]
        self._write_pvd(frames)
        self.frames = frames  # only once the pvd on disk lists it
        return path

    def truncate(self, t: float) -> None:
        """Forget frames with time > ``t`` (e.g. written after the checkpoint a run restarts from)."""
        kept = [fr for fr in self.frames if fr.time <= t]
        if len(kept) != len(self.frames):
            self._write_pvd(kept)
            self.frames = kept


# --------------------------------------------------------------------------------------------------
# checkpoints
# --------------------------------------------------------------------------------------------------
def save_checkpoint(
    path: str | os.PathLike, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]
) -> None:
    """Save ``arrays`` and the JSON-serialisable dict ``meta`` in one ``.npz`` (np.savez), atomically.

    ``meta`` is stored as a JSON string in a 0-d unicode array under ``"meta_json"``, so loading needs no
    pickle. JSON turns tuples into lists and NumPy scalars into Python numbers; floats round-trip exactly.
    """
    if _META_KEY in arrays:
        raise ValueError(f"array name {_META_KEY!r} not allowed; it is reserved for the meta dict")
    payload: dict[str, np.ndarray] = {}
    for key, value in arrays.items():
        a = np.asarray(value)
        if a.dtype.hasobject:
            raise ValueError(f"arrays[{key!r}] has dtype object; allowed: numeric, bool or string arrays")
        payload[key] = a
    payload[_META_KEY] = np.array(_dumps(dict(meta)))
    buf = _io.BytesIO()
    np.savez(buf, **payload)
    atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Load a checkpoint written by :func:`save_checkpoint`: ``(arrays, meta)``; never unpickles."""
    with np.load(path, allow_pickle=False) as f:
        if _META_KEY not in f.files:
            raise ValueError(f"{path} is not a taichi-isph checkpoint (no {_META_KEY!r} entry)")
        arrays = {k: f[k] for k in f.files if k != _META_KEY}
        meta = json.loads(str(f[_META_KEY][()]))
    return arrays, meta
