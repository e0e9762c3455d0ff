"""Helpers shared by the validation cases (not a case: the registry skips modules named ``_*``).

Nothing here imports Taichi; everything works on plain lists / NumPy arrays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

FRAMES_DIR = "vtu"  # a run folder's VTU series (kept with a killed run's resumable state, runner.clear_run_folder)


def frame_series(outdir, work, sim, frame_dt: float):
    """(series, next frame time): the run folder's VTU series of ``work`` (a ``taichi_isph.resume.WorkFolder``): a
    resumed run keeps the frames up to its checkpoint and goes on after the last, a new run starts it empty at
    ``sim.t``."""
    from pathlib import Path

    from taichi_isph.io import PvdSeries

    vtu = PvdSeries(Path(outdir) / FRAMES_DIR, "particles")
    vtu.truncate(work.resumed_from if work.resumed_from is not None else -math.inf)
    return vtu, (vtu.frames[-1].time + frame_dt if vtu.frames else sim.t)


def check_params(params, checks: Sequence[tuple[str, bool, str]]) -> None:
    """Raise the one-line ``ValueError`` naming the first field of ``params`` whose check failed, with its
    allowed range; ``checks`` = [(field name, ok, allowed), ...] (used by each case's ``Params``)."""
    for name, ok, allowed in checks:
        if not ok:
            raise ValueError(f"parameter {name}={getattr(params, name)!r} not allowed; allowed: {allowed}")


def window(values: Sequence[float], fraction: float) -> np.ndarray:
    """The last ``fraction`` of a time series (at least one sample), NaNs dropped."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return v
    k = max(1, int(math.ceil(fraction * v.size)))
    w = v[-k:]
    return w[np.isfinite(w)]


def window_mean(values: Sequence[float], fraction: float) -> float:
    """Mean over the last ``fraction`` of a time series (NaN if nothing finite is there)."""
    w = window(values, fraction)
    return float(w.mean()) if w.size else float("nan")


def window_std(values: Sequence[float], fraction: float) -> float:
    w = window(values, fraction)
    return float(w.std()) if w.size else float("nan")


def window_drift(values: Sequence[float], fraction: float) -> float:
    """Flatness of a series at its end: mean of the last fraction/2 minus mean of the fraction/2 before.

    Zero for a settled series; for a relaxing one it is about the change over half the window.
    """
    v = np.asarray(values, dtype=float)
    k = max(1, int(math.ceil(0.5 * fraction * v.size)))
    if v.size < 2 * k:
        return float("nan")
    last, before = v[-k:], v[-2 * k : -k]
    last, before = last[np.isfinite(last)], before[np.isfinite(before)]
    if not (last.size and before.size):
        return float("nan")
    return float(last.mean() - before.mean())


def unwrap_periodic(x: np.ndarray, centre: Sequence[float | None], length: Sequence[float | None]) -> np.ndarray:
    """Copy of positions ``x`` with each periodic axis a (``length[a]`` not None) mapped into
    [centre[a] − L/2, centre[a] + L/2), so that a body centred near ``centre`` is in one piece."""
    y = np.array(x, dtype=float, copy=True)
    for a, (c, L) in enumerate(zip(centre, length, strict=True)):
        if L is None or c is None:
            continue
        y[:, a] = c + (y[:, a] - c + 0.5 * L) % L - 0.5 * L
    return y


def finite(x) -> float:
    """float(x), NaN for None or anything non-numeric."""
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


def rounded(values, digits: int = 4) -> list:
    """A JSON-friendly list of floats rounded to ``digits`` significant decimals (NaN → None)."""
    out = []
    for v in np.asarray(values, dtype=float).reshape(-1):
        out.append(None if not math.isfinite(v) else float(f"{v:.{digits}g}"))
    return out


def save_figure(fig, path, paths: list) -> None:
    """Write a matplotlib figure as PNG (110 dpi), close it and append its path to ``paths``."""
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=110)
    plt.close(fig)
    paths.append(path)


def save_npz(path, **arrays) -> None:
    """A run's final state as a compressed ``.npz``, written atomically (a killed run leaves no torn file)."""
    import io

    from taichi_isph.io import atomic_write_bytes

    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())
