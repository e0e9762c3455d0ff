"""Resumable runs: a run of hours survives a killed job (a cluster's wall limit, a closed session).

A :class:`WorkFolder` keeps, every few samples of the run's observer, the series sampled so far
(``progress.json``, written first) and the simulation's checkpoint (``checkpoint.npz``, storage order: the
resumed run sums in the same order, so it gives the uninterrupted run's result). The same run started on the
folder continues from them; the samples taken after the checkpoint (a kill between the two writes) are cut.
A folder of another run (its ``run`` dict differs) is refused, or started afresh with ``replace_other``. Both files
are written atomically (:mod:`taichi_isph.io`). Used by the validation cases (their run folders) and
``tools/calibrate_wetting.py`` (its ``--out`` points)."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from .io import atomic_write_json

CHECKPOINT, PROGRESS = "checkpoint.npz", "progress.json"


class WorkFolder:
    """The resumable state of one run in ``path``: ``run`` names it (any JSON-able dict: the case's parameters);
    a checkpoint every ``checkpoint_samples`` samples (0, or no ``path``: none, the run only samples)."""

    def __init__(self, path, run: dict, checkpoint_samples: int = 2, replace_other: bool = False):
        if checkpoint_samples < 0:
            raise ValueError(f"checkpoint_samples={checkpoint_samples}; allowed: >= 0 (0: no checkpoints)")
        self.path = None if path is None else Path(path)
        self.replace_other = replace_other
        self.run = json.loads(json.dumps(run))  # as it reads back
        self.checkpoint_samples = checkpoint_samples if path is not None else 0
        self.series: dict[str, list] = {}
        self.extra: dict = {}
        self.times: list[float] = []  # simulated time of every sample
        self.resumed_from: float | None = None  # the checkpoint's time, where the run resumed
        self._wall0 = 0.0
        self._start = time.perf_counter()  # reset by start()

    def start(self, build: Callable[[], tuple], bodies=None):
        """The run's Simulation: resumed from the folder where it holds this run, else ``build()`` → (sim, extra)
        with ``extra`` a JSON-able dict kept with the series (what the run needs beside the simulation)."""
        from .simulation import Simulation

        saved = None
        if self.path is not None and (self.path / CHECKPOINT).exists() and (self.path / PROGRESS).exists():
            saved = json.loads((self.path / PROGRESS).read_text())
            if saved.get("run") != self.run:
                if not self.replace_other:
                    raise ValueError(f"{self.path} holds the run {saved.get('run')}; allowed: a work folder of "
                                     f"{self.run} (or a new one)")
                saved = None
        if saved is None:
            sim, self.extra = build()
        else:
            sim = Simulation.from_checkpoint(self.path / CHECKPOINT, bodies=bodies)
            keep = sum(1 for t in saved["times"] if t <= sim.t)
            self.times = saved["times"][:keep]
            self.series = {k: v[:keep] for k, v in saved["series"].items()}
            self.extra, self._wall0, self.resumed_from = saved["extra"], saved["wall_time_s"], sim.t
        self._start = time.perf_counter()
        return sim

    @property
    def wall_time_s(self) -> float:
        """Wall time of the run over all its starts."""
        return self._wall0 + time.perf_counter() - self._start

    def observer(self, every: float, sample: Callable):
        """An Observer every ``every`` seconds that calls ``sample(sim)`` → {key: value} (appended to
        ``self.series``) and keeps the folder's state every ``checkpoint_samples`` samples."""
        from .simulation import Observer

        return Observer(every, lambda sim: self.take(sim, sample),
                        next_t=self.times[-1] + every if self.times else 0.0)

    def take(self, sim, sample: Callable) -> None:
        """One sample (:meth:`record`), then the folder's state kept if it is a checkpoint's sample (the observer's
        call; a run that drives its own loop calls it after each sample interval)."""
        self.record(sim, sample)
        if self.checkpoint_samples and len(self.times) % self.checkpoint_samples == 0:
            self.save(sim)

    def record(self, sim, sample: Callable) -> None:
        """One sample: ``sample(sim)`` → {key: value} appended to ``self.series``, and its time."""
        for k, v in sample(sim).items():
            self.series.setdefault(k, []).append(v)
        self.times.append(sim.t)

    def summary(self) -> dict:
        """For a run's results: where it resumed (simulated time [s], None: it ran in one go) and its wall time."""
        return {"resumed_from_t_s": self.resumed_from, "wall_time_s_all_starts": self.wall_time_s}

    def save(self, sim) -> None:
        self.path.mkdir(parents=True, exist_ok=True)
        atomic_write_json(self.path / PROGRESS, {"run": self.run, "times": self.times, "series": self.series,
                                                 "extra": self.extra, "wall_time_s": self.wall_time_s},
                          indent=None)  # one line: a series may hold a slice of the liquid per sample
        sim.save_checkpoint(self.path / CHECKPOINT)

    def finish(self) -> None:
        """The run is done: its resumable state goes (a later start of it begins afresh)."""
        for name in (CHECKPOINT, PROGRESS) if self.path is not None else ():
            (self.path / name).unlink(missing_ok=True)
