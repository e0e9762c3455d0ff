"""The generic validation runner: plan → execute (parallel worker processes) → compare → results JSON.

* ``plan(cases, tier, sets)`` expands every case's variants into independent ``Run`` objects.
* ``execute(runs, jobs, arch, precision)`` runs them, one spawned process per run, at most ``jobs`` at
  once; each worker calls ``validation.runtime.init`` (``ti.init``) itself, then the case's ``simulate``
  in ``results/<case>/<tier>/<label>/`` and leaves ``run_result.json`` there. When every run of a case
  has finished, ``collect`` judges the metrics and writes ``results/<case>/<tier>.json`` atomically.
* ``sweep(cases, tier, sets, axes)`` plans every point of a Cartesian product of parameter values.
* A ``Run`` is plain JSON (``to_json``/``from_json``): a cluster sweep writes the runs as a plan file
  (``write_plan``, one JSON line per run), runs ``python -m validation.run_one`` per line (a job array),
  then ``python -m validation.collect PLAN`` (``collect`` per case).

A results file is *fresh* when its ``param_hash`` (sha256 over case, tier, arch, precision, every
variant's resolved params and the code version) matches the plan; ``execute(skip_fresh=True)`` skips
fresh cases. A results file holding a crashed run is never fresh.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.metadata
import importlib.util
import itertools
import json
import multiprocessing
import multiprocessing.connection
import os
import platform
import shutil
import signal
import subprocess
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from taichi_isph.runtime import threads_per_process

from . import protocol, registry, runtime
from .atomic import atomic_write_json, atomic_write_text

RESULTS_ENV = "TAICHI_ISPH_RESULTS"
RUN_RESULT = "run_result.json"
LOG_FILE = "log.txt"
SCHEMA = 1


def default_results_dir() -> Path:
    return Path(os.environ.get(RESULTS_ENV, "results"))


# -- runs ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Run:
    """One independent unit of work: a case × a variant × user overrides, at a tier.

    Resolved params: ``Params()`` ← ``TIERS[tier]`` ← ``variant`` ← ``overrides``. ``module`` is where the
    case is imported from (dotted name or .py path; None: found by name through discovery).
    """

    case: str
    tier: str
    overrides: dict = field(default_factory=dict)
    variant: dict = field(default_factory=dict)
    label: str = ""
    module: str | None = None

    def __post_init__(self):
        if not self.label:
            object.__setattr__(self, "label", protocol.variant_label(self.variant))

    def to_dict(self) -> dict:
        return protocol.to_jsonable(dataclasses.asdict(self))

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_dict(cls, d: Mapping) -> Run:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown Run field(s) {unknown}; allowed: {sorted(known)}")
        return cls(**dict(d))

    @classmethod
    def from_json(cls, text: str) -> Run:
        return cls.from_dict(json.loads(text))

    def load_case(self):
        return registry.load(self.module) if self.module else registry.load(_find_case(self.case))

    def params(self, module=None):
        module = module or self.load_case()
        return protocol.resolve_params(module, self.tier, self.variant, self.overrides)

    def outdir(self, results_dir: str | os.PathLike) -> Path:
        return Path(results_dir) / self.case / self.tier / self.label

    @property
    def key(self) -> str:
        return f"{self.case}/{self.tier}/{self.label}"


def _find_case(name: str, case_modules: Mapping | None = None) -> str:
    refs = registry.resolve_case_modules(case_modules)
    if name in refs:
        return refs[name]
    found = registry.discover(case_modules)
    if name not in found:
        raise ValueError(f"unknown case {name!r}; allowed: {sorted(found) or '(no cases found)'}")
    return found[name]


def available_cases(case_modules: Mapping | None = None, errors: dict | None = None) -> dict[str, str]:
    """{name: module reference} of every case the runner can find."""
    return registry.discover(case_modules, errors)


def plan(
    cases: Iterable[str] | None,
    tier: str,
    sets: Mapping | None = None,
    *,
    case_modules: Mapping | None = None,
) -> list[Run]:
    """Expand ``cases`` (None or empty: every case) at ``tier`` into runs, one per variant.

    ``sets`` are user overrides applied to every run; a key that is also a variant key replaces the
    variants' values (duplicates collapse), so ``--set theta0=45`` runs theta0=45 only. Raises ValueError
    naming the valid cases / tiers / Params fields; every run's params are resolved (and thereby
    validated by ``Params.__post_init__``) here.
    """
    if tier not in protocol.TIER_NAMES:
        raise ValueError(f"tier {tier!r} not allowed; allowed: {list(protocol.TIER_NAMES)}")
    sets = dict(sets or {})
    cases = list(cases or [])
    given = registry.resolve_case_modules(case_modules)
    if cases and all(c in given for c in cases):
        refs = given
    else:
        refs = registry.discover(case_modules)
    if not cases:
        cases = sorted(refs)
    unknown = [c for c in cases if c not in refs]
    if unknown:
        raise ValueError(f"unknown case {', '.join(map(repr, unknown))}; allowed: {sorted(refs) or '(none)'}")
    runs: list[Run] = []
    for name in dict.fromkeys(cases):
        module = registry.load(refs[name])
        protocol.check_case(module)
        protocol.check_keys(module.Params, sets, "--set")
        seen: set[str] = set()
        for raw in protocol.tier_variants(module, tier):
            label, variant = protocol.split_variant(raw)
            clash = [k for k in variant if k in sets]
            if clash:
                variant = {k: sets.get(k, v) for k, v in variant.items()}
                label = protocol.variant_label(variant)
            if label in seen:
                continue
            seen.add(label)
            run = Run(case=name, tier=tier, overrides=sets, variant=variant, label=label, module=refs[name])
            run.params(module)  # validate now: bad values are bad input, not a crashed run
            runs.append(run)
    return runs


def sweep(
    cases: Iterable[str] | None,
    tier: str,
    sets: Mapping | None = None,
    axes: Mapping[str, Iterable] | None = None,
    *,
    case_modules: Mapping | None = None,
) -> list[Run]:
    """``plan`` at every point of the Cartesian product of ``axes`` ({key: [v1, v2, ...]}), each point
    merged over ``sets``. A swept key that a variant does not set is appended to that variant's label
    (``w=1.00mm,mu=0.01``), so that every run has its own folder and all of a case's runs share one
    results file; a swept key that is a variant key replaces the variants' values (as in ``plan``).
    """
    axes = {k: list(v) for k, v in (axes or {}).items()}
    empty = [k for k, v in axes.items() if not v]
    if empty:
        raise ValueError(f"sweep over {empty} has no values; allowed: one or more values per key")
    clash = [k for k in axes if k in (sets or {})]
    if clash:
        raise ValueError(f"{clash} both set and swept; allowed: each key in one of --set and --sweep")
    base = plan(cases, tier, sets, case_modules=case_modules)  # bad cases / --set keys named as such
    if not axes:
        return base
    for ref in dict.fromkeys(r.module for r in base):
        protocol.check_keys(registry.load(ref).Params, axes, "--sweep")
    runs: list[Run] = []
    seen: set[tuple[str, str]] = set()
    for values in itertools.product(*axes.values()):
        point = dict(zip(axes, values, strict=True))
        for run in plan(cases, tier, {**(sets or {}), **point}, case_modules=case_modules):
            extra = {k: v for k, v in point.items() if k not in run.variant}
            if extra:
                tail = protocol.variant_label(extra)
                label = tail if run.label == protocol.DEFAULT_LABEL else f"{run.label},{tail}"
                run = dataclasses.replace(run, label=label)
            if (run.case, run.label) not in seen:
                seen.add((run.case, run.label))
                runs.append(run)
    return runs


def write_plan(runs: Iterable[Run], path) -> int:
    """The runs as JSON lines (one ``Run.to_json()`` per line, the unit of a job array), atomically."""
    lines = [r.to_json() for r in runs]
    atomic_write_text(Path(path), "".join(line + "\n" for line in lines))
    return len(lines)


def read_plan(path) -> list[Run]:
    """The runs of a plan file written by ``write_plan`` (blank lines ignored)."""
    text = Path(path).read_text()
    return [Run.from_json(line) for line in text.splitlines() if line.strip()]


# -- versions and hashing --------------------------------------------------------------------------


def repo_root() -> Path:
    return Path(__file__).resolve().parents[1]


def git_info(root: Path | None = None) -> dict:
    """{"git": HEAD hash or "unknown", "dirty": bool or None if git is unavailable}. Read-only git calls."""
    root = root or repo_root()
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10
        )
        git = head.stdout.strip() if head.returncode == 0 and head.stdout.strip() else "unknown"
        st = subprocess.run(
            ["git", "-C", str(root), "--no-optional-locks", "status", "--porcelain"],
            capture_output=True,
            text=True,
            timeout=10,
        )
        dirty = bool(st.stdout.strip()) if st.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        git, dirty = "unknown", None
    return {"git": git, "dirty": dirty}


def _dist_version(name: str) -> str:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def versions() -> dict:
    return {
        "python": platform.python_version(),
        "taichi": _dist_version("taichi"),
        "numpy": _dist_version("numpy"),
        "platform": platform.platform(),
        **git_info(),
    }


def _engine_sources() -> list[Path]:
    spec = importlib.util.find_spec("taichi_isph")
    if spec is None or not spec.submodule_search_locations:
        return []
    files: list[Path] = []
    for loc in spec.submodule_search_locations:
        files += sorted(Path(loc).rglob("*.py"))
    return files


def code_version(module) -> str:
    """sha256 over the engine's sources, the case module's source and the taichi/numpy versions.

    Content-based (not the git hash) so uncommitted edits count, and it works without git.
    """
    h = hashlib.sha256()
    for path in _engine_sources() + ([Path(module.__file__)] if getattr(module, "__file__", None) else []):
        h.update(path.name.encode())
        try:
            h.update(path.read_bytes())
        except OSError:
            h.update(b"<unreadable>")
    h.update(_dist_version("taichi").encode())
    h.update(_dist_version("numpy").encode())
    return h.hexdigest()


def param_hash(
    case: str, tier: str, resolved: Mapping[str, dict], code: str, arch: str, precision: str
) -> str:
    payload = {
        "case": case,
        "tier": tier,
        "params": resolved,
        "code_version": code,
        "arch": arch,
        "precision": precision,
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()


def results_path(results_dir, case: str, tier: str) -> Path:
    return Path(results_dir) / case / f"{tier}.json"


def group_runs(runs: Iterable[Run]) -> dict[tuple[str, str], list[Run]]:
    groups: dict[tuple[str, str], list[Run]] = {}
    for r in runs:
        groups.setdefault((r.case, r.tier), []).append(r)
    for (case, tier), rs in groups.items():
        labels = [r.label for r in rs]
        if len(set(labels)) != len(labels):
            raise ValueError(f"runs of {case}/{tier} have duplicate labels: {labels}")
    return groups


def group_hash(runs: list[Run], arch: str, precision: str) -> str:
    module = runs[0].load_case()
    resolved = {r.label: protocol.params_to_dict(r.params(module)) for r in runs}
    return param_hash(runs[0].case, runs[0].tier, resolved, code_version(module), arch, precision)


def is_fresh(runs: list[Run], arch: str, precision: str, results_dir) -> bool:
    path = results_path(results_dir, runs[0].case, runs[0].tier)
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return False
    if any(not v.get("ok", False) for v in old.get("variants", [])):
        return False
    return old.get("param_hash") == group_hash(runs, arch, precision)


# -- one run (inside the worker process) -----------------------------------------------------------


def _failure(run: Run, exc_text: str, tb: str = "", wall: float = 0.0) -> dict:
    return {
        "run": run.to_dict(),
        "label": run.label,
        "ok": False,
        "error_message": exc_text,
        "traceback": tb,
        "measured": {},
        "series": {},
        "expected": {},
        "extra": {},
        "wall_time_s": wall,
    }


def execute_one(run: Run, arch: str, precision: str, results_dir, threads: int | None = None) -> dict:
    """Run one ``Run`` in this process: init Taichi, simulate, reference; write and return run_result.json.

    Exceptions are caught and recorded (``ok: false``); only the result file's own write can raise.
    """
    outdir = run.outdir(results_dir)
    t0 = time.perf_counter()
    result: dict
    try:
        outdir.mkdir(parents=True, exist_ok=True)
        arch_info = runtime.init(arch, precision, threads)
        module = run.load_case()
        params = run.params(module)
        t_sim = time.perf_counter()
        raw = module.simulate(params, outdir, arch_info)
        wall = time.perf_counter() - t_sim
        if not isinstance(raw, Mapping) or not isinstance(raw.get("metrics"), Mapping):
            raise TypeError(f"simulate() must return a dict with a 'metrics' dict, got {type(raw).__name__}")
        expected = module.reference(params)
        if not isinstance(expected, Mapping):
            raise TypeError(f"reference() must return a dict, got {type(expected).__name__}")
        result = {
            "run": run.to_dict(),
            "label": run.label,
            "ok": True,
            "error_message": None,
            "traceback": "",
            "params": protocol.params_to_dict(params),
            "measured": protocol.to_jsonable(raw["metrics"]),
            "series": protocol.to_jsonable(raw.get("series", {})),
            "extra": protocol.to_jsonable({k: v for k, v in raw.items() if k not in ("metrics", "series")}),
            "expected": protocol.to_jsonable(expected),
            "arch_info": arch_info.to_dict(),
            "wall_time_s": wall,
            "init_time_s": t_sim - t0,
        }
    except Exception as exc:  # noqa: BLE001 - recorded, the other runs go on
        result = _failure(
            run, f"{type(exc).__name__}: {exc}", traceback.format_exc(), time.perf_counter() - t0
        )
    atomic_write_json(outdir / RUN_RESULT, result)
    return result


def run_status(run: Run, results_dir) -> str:
    """One line on where ``run`` stands in ``results_dir``: done (its ``run_result.json``), resumable (a killed or
    running run's ``progress.json``: its samples, simulated time, wall time and last sample), or not started."""
    from taichi_isph.resume import PROGRESS

    outdir = run.outdir(results_dir)
    name = f"{run.case}/{run.tier}/{run.label}"
    if (outdir / RUN_RESULT).exists():
        return f"{name}: done"
    try:
        saved = json.loads((outdir / PROGRESS).read_text())
    except FileNotFoundError:
        return f"{name}: not started"
    except (OSError, ValueError) as exc:
        return f"{name}: unreadable {PROGRESS} ({' '.join(str(exc).split())})"
    last = {k: v[-1] for k, v in saved["series"].items() if v and isinstance(v[-1], int | float)}
    shown = ", ".join(f"{k} {v:.4g}" for k, v in list(last.items())[:6])
    times = saved["times"]
    return (f"{name}: resumable at t = {times[-1] if times else 0.0:.4g} s, {len(times)} samples, "
            f"{saved['wall_time_s'] / 3600:.2f} h of wall time so far" + (f"; last sample: {shown}" if shown else ""))


def clear_run_folder(outdir: Path) -> None:
    """Empty a run's folder for a new start, but for a killed run's resumable state (``taichi_isph.resume``: a case
    that keeps one resumes from it), its VTU series (the resumed run drops the frames after its checkpoint) and
    that run's log, which the new start goes on after."""
    from taichi_isph.resume import CHECKPOINT, PROGRESS
    from validation._common import FRAMES_DIR

    outdir.mkdir(parents=True, exist_ok=True)
    keep = (CHECKPOINT, PROGRESS, LOG_FILE, FRAMES_DIR) if (outdir / PROGRESS).exists() else ()
    for entry in outdir.iterdir():
        if entry.name in keep:
            continue
        if entry.is_dir():
            shutil.rmtree(entry)
        else:
            entry.unlink()


def _worker(run_json: str, arch: str, precision: str, results_dir: str, threads: int | None) -> None:
    """Entry point of a spawned worker: the run's folder cleared (``clear_run_folder``), output to the run's log
    file, then ``execute_one``."""
    run = Run.from_json(run_json)
    outdir = run.outdir(results_dir)
    clear_run_folder(outdir)
    log = open(outdir / LOG_FILE, "a", buffering=1)  # noqa: SIM115 - lives as long as the process
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(log.fileno(), 1)  # also catches Taichi's C++ output
    os.dup2(log.fileno(), 2)
    sys.stdout = sys.stderr = log
    execute_one(run, arch, precision, results_dir, threads)


# -- many runs -------------------------------------------------------------------------------------


@dataclass
class Outcome:
    """A case × tier after ``execute``: the results file, its content, and whether it was skipped as fresh."""

    case: str
    tier: str
    path: Path
    data: dict
    skipped: bool = False

    @property
    def passed(self) -> bool:
        return bool(self.data.get("passed"))


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _exit_text(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"signal {-code} ({signal.Signals(-code).name})"
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"


def _log_tail(outdir: Path, n: int = 15) -> str:
    try:
        lines = (outdir / LOG_FILE).read_text(errors="replace").splitlines()
    except OSError:
        return ""
    return "\n".join(lines[-n:])


def _read_result(run: Run, results_dir, exitcode: int | None, timed_out: float | None) -> dict:
    outdir = run.outdir(results_dir)
    if timed_out is None:
        try:
            res = json.loads((outdir / RUN_RESULT).read_text())
            if res.get("run") == run.to_dict():
                return res
        except (OSError, ValueError):
            pass
    if timed_out is not None:
        why = f"timed out after {timed_out:g} s"
    elif exitcode is None:  # collect() of a plan's runs: this one has not run, or was killed
        why = f"no {RUN_RESULT} for this run (not run yet, or killed)"
    else:
        why = f"worker died ({_exit_text(exitcode)}) without a result"
    return _failure(run, f"{why}; log: {outdir / LOG_FILE}", _log_tail(outdir))


def execute(
    runs: list[Run],
    jobs: int = 1,
    arch: str = "cpu",
    precision: str = "f64",
    *,
    results_dir: str | os.PathLike | None = None,
    skip_fresh: bool = False,
    timeout_s: float | None = None,
    threads: int | None = None,
    log: Callable[[str], None] | None = _stderr,
) -> list[Outcome]:
    """Run ``runs`` in spawned worker processes (one per run, ≤ ``jobs`` at once); write every case's
    ``results/<case>/<tier>.json`` as soon as its runs are done. Returns one Outcome per case × tier.

    CPU threads are shared: each CPU worker's Taichi may use ``threads`` (default ``cpu_count // jobs``).
    """
    runtime.check(arch, precision)
    if int(jobs) < 1:
        raise ValueError(f"jobs {jobs!r} not allowed; allowed: an integer >= 1")
    jobs = int(jobs)
    results_dir = Path(results_dir if results_dir is not None else default_results_dir()).resolve()
    log = log or (lambda _msg: None)
    groups = group_runs(runs)
    outcomes: dict[tuple[str, str], Outcome] = {}
    todo: list[Run] = []
    hashes: dict[tuple[str, str], str] = {}
    for key, rs in groups.items():
        hashes[key] = group_hash(rs, arch, precision)
        path = results_path(results_dir, *key)
        if skip_fresh and is_fresh(rs, arch, precision, results_dir):
            outcomes[key] = Outcome(*key, path=path, data=json.loads(path.read_text()), skipped=True)
            log(f"fresh  {key[0]}/{key[1]}: {path} (skipped)")
        else:
            todo += rs
    if threads is None and arch == "cpu":
        threads = threads_per_process(jobs)
    ctx = multiprocessing.get_context("spawn")
    pending = {key: len(rs) for key, rs in groups.items() if key not in outcomes}
    done: dict[tuple[str, str], list[dict]] = {key: [] for key in pending}
    t_first: dict[tuple[str, str], float] = {}
    queue = list(todo)
    running: dict = {}  # sentinel -> (process, run, start time)
    n_total, n_done = len(todo), 0
    try:
        while queue or running:
            while queue and len(running) < jobs:
                run = queue.pop(0)
                proc = ctx.Process(
                    target=_worker,
                    name=f"isph:{run.key}",
                    args=(run.to_json(), arch, precision, str(results_dir), threads),
                )
                proc.start()
                running[proc.sentinel] = (proc, run, time.perf_counter())
                t_first.setdefault((run.case, run.tier), time.perf_counter())
                log(f"start  {run.key}")
            wait_s = None
            if timeout_s is not None:
                now = time.perf_counter()
                wait_s = max(0.0, min(t0 + timeout_s - now for _, _, t0 in running.values()))
            ready = multiprocessing.connection.wait(list(running), timeout=wait_s)
            now = time.perf_counter()
            finished = []
            for sentinel, (proc, run, t0) in list(running.items()):
                over = timeout_s is not None and now - t0 > timeout_s and sentinel not in ready
                if sentinel in ready or over:
                    if over:
                        proc.terminate()
                    proc.join(10)
                    if proc.is_alive():
                        proc.kill()
                        proc.join()
                    del running[sentinel]
                    finished.append((run, proc.exitcode, timeout_s if over else None, now - t0))
            for run, code, over, dt in finished:
                res = _read_result(run, results_dir, code, over)
                n_done += 1
                status = "ok" if res["ok"] else "FAILED: " + res["error_message"].splitlines()[0]
                log(f"[{n_done}/{n_total}] {run.key}: {status} ({dt:.1f} s)")
                key = (run.case, run.tier)
                done[key].append(res)
                pending[key] -= 1
                if pending[key] == 0:
                    order = [r.label for r in groups[key]]
                    res_sorted = sorted(done[key], key=lambda d: order.index(d["label"]))
                    data = collect(
                        groups[key],
                        res_sorted,
                        arch=arch,
                        precision=precision,
                        results_dir=results_dir,
                        elapsed=now - t_first[key],
                        phash=hashes[key],
                    )
                    outcomes[key] = Outcome(*key, path=results_path(results_dir, *key), data=data)
                    log(f"wrote  {outcomes[key].path}: {'passed' if data['passed'] else 'FAILED'}")
    finally:
        for proc, _run, _t0 in running.values():  # interrupted: stop only the workers we started
            proc.terminate()
            proc.join(5)
            if proc.is_alive():
                proc.kill()
    return [outcomes[key] for key in groups]


# -- judging and the results file ------------------------------------------------------------------


def collect(
    runs: list[Run],
    run_results: list[dict] | None = None,
    *,
    arch: str,
    precision: str,
    results_dir=None,
    elapsed: float | None = None,
    phash: str | None = None,
) -> dict:
    """Judge the runs of one case × tier and write ``results/<case>/<tier>.json`` atomically.

    ``run_results`` default to the ``run_result.json`` files in the runs' folders (cluster use).
    """
    results_dir = Path(results_dir if results_dir is not None else default_results_dir())
    case, tier = runs[0].case, runs[0].tier
    if run_results is None:
        run_results = [_read_result(r, results_dir, None, None) for r in runs]
    module = runs[0].load_case()
    tolerances = (module.TOLERANCES or {}).get(tier, {})
    paper = getattr(module, "PAPER", None) or {}
    prefix = not (len(runs) == 1 and runs[0].label == protocol.DEFAULT_LABEL)
    metrics: dict[str, dict] = {}
    variants, params, series, walls = [], {}, {}, {}
    for run, res in zip(runs, run_results, strict=True):
        label = run.label
        p = protocol.params_to_dict(run.params(module))
        params[label] = p
        series[label] = res.get("series", {})
        walls[label] = res.get("wall_time_s", 0.0)
        judged = protocol.compare(res.get("measured", {}), res.get("expected", {}), tolerances, paper, label)
        if not res["ok"]:
            if not judged:
                judged = {"run": protocol.compare_one(None, None, None)}
            judged = {
                n: dataclasses.replace(m, passed=False, error_message=res["error_message"])
                for n, m in judged.items()
            }
        for name, m in judged.items():
            full = f"{label}/{name}" if prefix else name
            metrics[full] = {**m.to_dict(), "variant": label, "metric": name}
        variants.append(
            {
                "label": label,
                "variant": run.variant,
                "overrides": run.overrides,
                "ok": res["ok"],
                "error_message": res.get("error_message"),
                "traceback": res.get("traceback", ""),
                "outdir": str(run.outdir(results_dir)),
                "wall_time_s": res.get("wall_time_s", 0.0),
                "init_time_s": res.get("init_time_s"),
                "arch_info": res.get("arch_info"),
                "extra": res.get("extra", {}),
            }
        )
    combine = getattr(module, "combine", None)
    if callable(combine) and len(runs) > 1 and all(res["ok"] for res in run_results):
        measured, expected = combine({run.label: res.get("measured", {}) for run, res in zip(runs, run_results,
                                                                                            strict=True)})
        label = protocol.COMBINED_LABEL
        for name in measured:
            m = protocol.compare_one(measured[name], expected.get(name), tolerances.get(f"{label}/{name}"),
                                     paper.get(f"{label}/{name}"))
            metrics[f"{label}/{name}"] = {**m.to_dict(), "variant": label, "metric": name}
    judged_pass = [m["pass"] for m in metrics.values() if m["pass"] is not None]
    passed = all(v["ok"] for v in variants) and all(judged_pass)
    data = {
        "schema": SCHEMA,
        "case": case,
        "tier": tier,
        "module": runs[0].module,
        "description": (module.__doc__ or "").strip(),
        "reference": module.REFERENCE,
        "assumptions": list(module.ASSUMPTIONS),
        "param_hash": phash or group_hash(runs, arch, precision),
        "code_version": code_version(module),
        "versions": versions(),
        "arch": arch,
        "precision": precision,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "wall_time_s": {"total": float(sum(walls.values())), "elapsed": elapsed, "variants": walls},
        "passed": passed,
        "n_pass": sum(1 for x in judged_pass if x),
        "n_fail": sum(1 for x in judged_pass if not x),
        "overrides": runs[0].overrides,
        "params": params,
        "metrics": metrics,
        "series": series,
        "variants": variants,
    }
    data = protocol.to_jsonable(data)
    atomic_write_json(results_path(results_dir, case, tier), data)
    return data
