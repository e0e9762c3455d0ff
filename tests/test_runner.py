"""The validation runner and its protocol, exercised with the engine-free toy case (tests/toy_case.py)."""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import types
from pathlib import Path

import pytest

from validation import atomic, cli, protocol, registry, runner, runtime
from validation.protocol import Tolerance
from validation.runner import Run, execute, plan

TOY_PATH = str(Path(__file__).with_name("toy_case.py").resolve())
CASES = {"projectile": TOY_PATH}
toy = registry.load(TOY_PATH)
_real_engine_sources = runner._engine_sources

REQUIRED_KEYS = {
    "case",
    "tier",
    "params",
    "param_hash",
    "versions",
    "arch",
    "precision",
    "wall_time_s",
    "passed",
    "metrics",
    "series",
    "assumptions",
    "reference",
}
METRIC_KEYS = {"measured", "expected", "error", "tolerance", "pass", "basis", "paper"}


@pytest.fixture(scope="module", autouse=True)
def _engine_sources_frozen():
    """The engine is edited concurrently: hash no engine file here, so freshness compares only our runs.
    ``test_code_version_follows_the_sources`` checks the engine part of the hash on its own."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(runner, "_engine_sources", lambda: [])
        yield


def _execute(runs, tmp, jobs=2, **kw):
    return execute(runs, jobs, "cpu", "f64", results_dir=tmp, log=None, **kw)


@pytest.fixture(scope="module")
def ci_results(tmp_path_factory):
    """The toy case at the ci tier (two variants), run with jobs=2."""
    tmp = tmp_path_factory.mktemp("ci")
    runs = plan(["projectile"], "ci", {}, case_modules=CASES)
    (outcome,) = _execute(runs, tmp, jobs=2)
    return tmp, runs, outcome


# -- protocol --------------------------------------------------------------------------------------


def test_toy_case_follows_protocol():
    protocol.check_case(toy)


def test_check_case_lists_every_problem():
    bad = types.ModuleType("bad_case")
    for name in ("NAME", "REFERENCE", "ASSUMPTIONS", "Params", "simulate", "reference"):
        setattr(bad, name, getattr(toy, name))
    bad.__doc__ = "doc"
    bad.TIERS = {"smoke": {"nonexistent": 1}, "ci": {}}  # a missing tier and an unknown key
    bad.TOLERANCES = {"ci": {"range": 0.01}}  # not a Tolerance
    with pytest.raises(protocol.CaseError) as err:
        protocol.check_case(bad)
    msg = str(err.value)
    assert "TIERS must have exactly the keys" in msg and "TOLERANCES['ci']" in msg
    missing = types.ModuleType("empty_case")
    with pytest.raises(protocol.CaseError, match="lacks"):
        protocol.check_case(missing)


def test_every_case_in_validation_follows_protocol():
    """The conformance gate for the real cases in validation/ (none may be there yet)."""
    for ref in registry.builtin_refs():
        module = registry.load(ref)
        if registry.is_case(module):
            protocol.check_case(module)
            assert module.NAME == ref.rsplit(".", 1)[1], f"{ref}: NAME must equal the module name"


def test_tolerance_checks_its_fields():
    with pytest.raises(ValueError, match="kind 'pct'.*allowed"):
        Tolerance("pct", 0.1, "basis")
    with pytest.raises(ValueError, match="basis"):
        Tolerance("rel", 0.1, "")
    with pytest.raises(ValueError, match="value"):
        Tolerance("abs", -1.0, "basis")


def test_compare_errors_and_verdicts():
    tol = {
        "a": Tolerance("abs", 0.1, "b"),
        "r": Tolerance("rel", 0.01, "b"),
        "nan": Tolerance("abs", 1, "b"),
        "missing": Tolerance("abs", 1, "b"),
        "zero": Tolerance("rel", 0.1, "b"),
    }
    m = protocol.compare(
        {"a": 1.05, "r": 2.1, "nan": math.nan, "info": 3.0, "zero": 0.5},
        {"a": 1.0, "r": 2.0, "nan": 0.0, "info": 2.0, "missing": 1.0, "zero": 0.0},
        tol,
    )
    assert m["a"].error == pytest.approx(0.05) and m["a"].passed is True
    assert m["r"].error == pytest.approx(0.05) and m["r"].passed is False
    assert "exceeds tolerance" in m["r"].error_message
    assert m["nan"].passed is False and "nan" in m["nan"].error_message
    assert m["missing"].passed is False and m["missing"].error_message == "not measured"
    assert m["zero"].passed is False and m["zero"].error == math.inf
    assert m["info"].passed is None and m["info"].error == pytest.approx(0.5)  # reported only
    d = m["a"].to_dict()
    assert METRIC_KEYS <= set(d) and d["pass"] is True and d["tolerance"]["kind"] == "abs"


def test_variant_labels():
    assert protocol.variant_label({}) == "default"
    assert protocol.variant_label({"theta0": 30.0}) == "theta0=30"
    assert protocol.variant_label({"theta0": 30, "profile": "cos/ine"}) == "theta0=30,profile=cos_ine"
    assert protocol.variant_label({"label": "wide", "theta0": 30}) == "wide"


# -- planning --------------------------------------------------------------------------------------


def test_plan_expands_variants():
    runs = plan(["projectile"], "ci", {}, case_modules=CASES)
    assert [r.label for r in runs] == ["angle_deg=30", "angle_deg=60"]
    assert [r.params().angle_deg for r in runs] == [30.0, 60.0]
    assert all(r.params().dt == 1e-3 for r in runs)  # TIERS["ci"]
    (smoke,) = plan(["projectile"], "smoke", {}, case_modules=CASES)
    assert smoke.label == "default" and smoke.params().dt == 1e-2
    runs = plan(["projectile"], "ci", {"v0": 10}, case_modules=CASES)  # a user override reaches every run
    assert [r.params().v0 for r in runs] == [10.0, 10.0] and isinstance(runs[0].params().v0, float)
    (one,) = plan(["projectile"], "ci", {"angle_deg": 45}, case_modules=CASES)  # overrides the variant key
    assert one.label == "angle_deg=45" and one.params().angle_deg == 45.0


def test_plan_rejects_unknown_case_listing_valid_ones():
    with pytest.raises(ValueError) as err:
        plan(["nope"], "ci", {}, case_modules=CASES)
    assert "'nope'" in str(err.value) and "projectile" in str(err.value)


def test_plan_rejects_unknown_key_listing_params_fields():
    with pytest.raises(ValueError) as err:
        plan(["projectile"], "ci", {"speed": 3}, case_modules=CASES)
    msg = str(err.value)
    assert "'speed'" in msg and all(f in msg for f in ("v0", "angle_deg", "g", "dt", "crash"))
    with pytest.raises(ValueError, match="tier 'fast' not allowed"):
        plan(["projectile"], "fast", {}, case_modules=CASES)
    with pytest.raises(ValueError, match="dt=-1"):  # Params.__post_init__ runs at plan time
        plan(["projectile"], "ci", {"dt": -1}, case_modules=CASES)


def test_sweep_is_the_cartesian_product_with_labels_per_point():
    runs = runner.sweep(["projectile"], "ci", {"g": 9.0}, {"v0": [10, 20], "dt": [1e-3, 2e-3]},
                        case_modules=CASES)
    # 2 variants (angle_deg) × 2 × 2 points; the swept keys that no variant sets join the label
    assert len(runs) == 8 and len({r.label for r in runs}) == 8
    assert runs[0].label == "angle_deg=30,v0=10,dt=0.001"
    assert {(r.params().v0, r.params().dt, r.params().angle_deg) for r in runs} == {
        (v, d, a) for v in (10.0, 20.0) for d in (1e-3, 2e-3) for a in (30.0, 60.0)}
    assert all(r.params().g == 9.0 for r in runs)
    swept = runner.sweep(["projectile"], "ci", {}, {"angle_deg": [40, 50]}, case_modules=CASES)
    assert [r.label for r in swept] == ["angle_deg=40", "angle_deg=50"]  # a variant key: replaces it
    assert runner.sweep(["projectile"], "ci", {}, {}, case_modules=CASES) == plan(
        ["projectile"], "ci", {}, case_modules=CASES)
    with pytest.raises(ValueError, match="both set and swept"):
        runner.sweep(["projectile"], "ci", {"v0": 1}, {"v0": [2]}, case_modules=CASES)
    with pytest.raises(ValueError, match="v0=-1"):
        runner.sweep(["projectile"], "ci", {}, {"v0": [1, -1]}, case_modules=CASES)


def test_cli_sweep_values():
    assert cli.parse_sweeps(["a=30,45,60", "b=[0.01, 0.02]", "c=smooth,cosine"]) == {
        "a": [30, 45, 60], "b": [0.01, 0.02], "c": ["smooth", "cosine"]}
    with pytest.raises(ValueError, match="allowed: KEY=V1,V2"):
        cli.parse_sweeps(["a="])


def test_emitted_plan_runs_line_by_line_then_collects(toy_env, tmp_path, capsys):
    """The cluster path: --emit-plan writes JSON lines, run_one runs each, collect judges them."""
    plan_file = tmp_path / "plan.jsonl"
    res = tmp_path / "res"
    args = ["projectile", "--tier", "smoke", "--sweep", "v0=10,20", "--emit-plan", str(plan_file),
            "--results-dir", str(res)]
    assert cli.main(args) == 0
    assert "wrote 2 runs" in capsys.readouterr().out and not res.exists()  # nothing ran
    lines = plan_file.read_text().splitlines()
    assert [Run.from_json(line).label for line in lines] == ["v0=10", "v0=20"]
    collect_main = __import__("validation.collect").collect.main
    assert collect_main([str(plan_file), "--results-dir", str(res)]) == 1  # not run yet: failed runs
    capsys.readouterr()
    first = Run.from_json(lines[0]).outdir(res)  # a killed run's resumable state (taichi_isph.resume)
    first.mkdir(parents=True)
    (first / "progress.json").write_text(json.dumps({"times": [0.5, 1.0], "series": {"x": [1.0, 2.5]},
                                                     "wall_time_s": 7200.0, "run": {}, "extra": {}}))
    assert collect_main([str(plan_file), "--results-dir", str(res), "--status"]) == 0
    assert capsys.readouterr().out.splitlines() == [
        "projectile/smoke/v0=10: resumable at t = 1 s, 2 samples, 2.00 h of wall time so far; last sample: x 2.5",
        "projectile/smoke/v0=20: not started"]
    for line in lines:
        proc = subprocess.run([sys.executable, "-m", "validation.run_one", "-", "--results-dir", str(res),
                               "--threads", "1"], input=line, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
    assert collect_main([str(plan_file), "--results-dir", str(res)]) == 0
    capsys.readouterr()
    assert collect_main([str(plan_file), "--results-dir", str(res), "--status"]) == 0
    assert capsys.readouterr().out.split() == ["projectile/smoke/v0=10:", "done", "projectile/smoke/v0=20:", "done"]
    data = json.loads((res / "projectile" / "smoke.json").read_text())
    assert data["passed"] and sorted(data["params"]) == ["v0=10", "v0=20"]
    assert data["params"]["v0=20"]["v0"] == 20.0
    assert collect_main([str(tmp_path / "missing.jsonl")]) == 2


def test_run_is_json_serialisable():
    (run,) = plan(["projectile"], "smoke", {"v0": 12.5}, case_modules=CASES)
    back = Run.from_json(run.to_json())
    assert back == run and back.params() == run.params()
    assert json.loads(run.to_json())["overrides"] == {"v0": 12.5}
    bare = Run("projectile", "ci", {"v0": 3.0})
    assert bare.label == "default" and Run.from_json(bare.to_json()) == bare
    with pytest.raises(ValueError, match="unknown Run field"):
        Run.from_dict({"case": "x", "tier": "ci", "colour": 1})


# -- execution and the results file ----------------------------------------------------------------


def test_results_json_has_every_required_key(ci_results):
    tmp, runs, outcome = ci_results
    path = tmp / "projectile" / "ci.json"
    assert outcome.path == path and path.is_file()
    data = json.loads(path.read_text())
    assert REQUIRED_KEYS <= set(data)
    assert data["case"] == "projectile" and data["tier"] == "ci"
    assert data["arch"] == "cpu" and data["precision"] == "f64"
    assert len(data["param_hash"]) == 64
    assert {"python", "taichi", "numpy", "git", "dirty"} <= set(data["versions"])
    assert set(data["params"]) == {"angle_deg=30", "angle_deg=60"}
    assert data["params"]["angle_deg=60"]["angle_deg"] == 60.0
    assert set(data["wall_time_s"]["variants"]) == set(data["params"]) and data["wall_time_s"]["total"] >= 0
    assert set(data["series"]) == set(data["params"]) and len(data["series"]["angle_deg=30"]["x"]) > 10
    assert data["assumptions"] == toy.ASSUMPTIONS and data["reference"] == toy.REFERENCE
    for name, m in data["metrics"].items():
        assert METRIC_KEYS <= set(m), name
    r30 = data["metrics"]["angle_deg=30/range"]
    assert r30["pass"] is True and r30["paper"] == 35.31 and r30["tolerance"]["kind"] == "rel"
    assert r30["error"] == pytest.approx((r30["measured"] - r30["expected"]) / r30["expected"])
    h = data["metrics"]["angle_deg=60/max_height"]
    assert h["pass"] is False and h["error"] == pytest.approx(h["measured"] - h["expected"])  # abs
    assert data["metrics"]["angle_deg=30/steps"]["pass"] is None  # reported only
    ratio = data["metrics"]["combined/range_ratio"]  # the cross-variant hook (protocol: combine)
    assert ratio["pass"] is True and ratio["expected"] == 1.0 and ratio["variant"] == "combined"
    assert data["passed"] is False  # max_height fails on purpose
    # each worker initialised Taichi itself and wrote its own folder
    for v in data["variants"]:
        assert v["ok"] and v["arch_info"]["backend"] == "x64" and v["arch_info"]["precision"] == "f64"
        assert (Path(v["outdir"]) / "trajectory.csv").is_file()
        assert "Starting on arch=x64" in (Path(v["outdir"]) / runner.LOG_FILE).read_text()


def test_parallel_and_serial_runs_agree(ci_results, tmp_path):
    _, runs, parallel = ci_results
    (serial,) = _execute(runs, tmp_path, jobs=1)
    strip = lambda o: {
        n: (m["measured"], m["expected"], m["error"], m["pass"]) for n, m in o.data["metrics"].items()
    }
    assert strip(serial) == strip(parallel)
    assert serial.data["param_hash"] == parallel.data["param_hash"]


def test_results_written_atomically(ci_results, monkeypatch):
    """collect() (the cluster path: it rereads run_result.json) writes via a temp file + os.replace."""
    tmp, runs, _ = ci_results
    target = tmp / "projectile" / "ci.json"
    before = target.read_text()
    calls = []
    real_replace = os.replace
    monkeypatch.setattr(
        os, "replace", lambda src, dst: (calls.append((Path(src), Path(dst))), real_replace(src, dst))[1]
    )
    data = runner.collect(runs, arch="cpu", precision="f64", results_dir=tmp)
    assert [dst for _, dst in calls] == [target]
    src = calls[0][0]
    assert src.parent == target.parent and src != target and not src.exists()
    assert json.loads(target.read_text())["metrics"] == json.loads(before)["metrics"] == data["metrics"]
    with pytest.raises(TypeError):  # unserialisable: the old file stays whole
        atomic.atomic_write_json(target, {"bad": object()})
    assert json.loads(target.read_text())["metrics"] == data["metrics"]
    assert sorted(p.name for p in target.parent.iterdir() if p.name.startswith(".")) == []


def test_fresh_results_are_skipped(tmp_path):
    runs = plan(["projectile"], "smoke", {}, case_modules=CASES)
    (first,) = _execute(runs, tmp_path)
    assert not first.skipped and runner.is_fresh(runs, "cpu", "f64", tmp_path)
    mtime = first.path.stat().st_mtime_ns
    lines = []
    (again,) = execute(runs, 1, "cpu", "f64", results_dir=tmp_path, skip_fresh=True, log=lines.append)
    assert again.skipped and again.data["param_hash"] == first.data["param_hash"]
    assert first.path.stat().st_mtime_ns == mtime and not any(x.startswith("start") for x in lines)
    assert not runner.is_fresh(runs, "cpu", "f32", tmp_path)  # precision is part of the hash
    changed = plan(["projectile"], "smoke", {"v0": 21.0}, case_modules=CASES)
    assert not runner.is_fresh(changed, "cpu", "f64", tmp_path)
    (rerun,) = _execute(changed, tmp_path, skip_fresh=True)
    assert not rerun.skipped and rerun.data["param_hash"] != first.data["param_hash"]
    assert rerun.data["params"]["default"]["v0"] == 21.0


def test_code_version_follows_the_sources(tmp_path, monkeypatch):
    assert any(p.name == "params.py" and p.parent.name == "taichi_isph" for p in _real_engine_sources())
    src = tmp_path / "engine.py"
    src.write_text("x = 1\n")
    monkeypatch.setattr(runner, "_engine_sources", lambda: [src])
    v1 = runner.code_version(toy)
    assert runner.code_version(toy) == v1
    src.write_text("x = 2\n")
    assert runner.code_version(toy) != v1
    assert runner.param_hash("c", "ci", {"default": {"a": 1}}, v1, "cpu", "f64") != runner.param_hash(
        "c", "ci", {"default": {"a": 2}}, v1, "cpu", "f64"
    )


def test_crashing_runs_are_recorded_and_do_not_stop_others(tmp_path):
    ci30, ci60 = plan(["projectile"], "ci", {}, case_modules=CASES)
    raising = Run(ci30.case, ci30.tier, {"crash": "raise"}, ci30.variant, ci30.label, ci30.module)
    dying = Run("projectile", "paper", {"crash": "exit"}, module=ci30.module)  # the process itself dies
    mixed, died = _execute([raising, ci60, dying], tmp_path, jobs=2)
    for o, label, why in (
        (mixed, "angle_deg=30/", "RuntimeError: toy case asked to crash"),
        (died, "", "exit code 3"),
    ):
        assert o.passed is False and o.data["passed"] is False
        v = o.data["variants"][0]
        assert not v["ok"] and why in v["error_message"]
        crashed = {n: m for n, m in o.data["metrics"].items() if n.startswith(label)}
        assert crashed and all(m["pass"] is False and why in m["error_message"] for m in crashed.values())
    assert "Traceback" in mixed.data["variants"][0]["traceback"]
    assert mixed.data["variants"][1]["ok"] and mixed.data["metrics"]["angle_deg=60/range"]["pass"] is True
    assert not runner.is_fresh([raising, ci60], "cpu", "f64", tmp_path)  # crashed results are rerun


def test_a_run_past_its_timeout_is_killed_and_failed(tmp_path):
    runs = plan(["projectile"], "paper", {}, case_modules=CASES)
    (o,) = _execute(runs, tmp_path, timeout_s=0.5)
    assert not o.passed and "timed out after" in o.data["variants"][0]["error_message"]


def test_run_one_executes_a_serialised_run_then_collect(tmp_path):
    (run,) = plan(["projectile"], "smoke", {}, case_modules=CASES)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "validation.run_one",
            run.to_json(),
            "--results-dir",
            str(tmp_path),
            "--threads",
            "1",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    res = json.loads((run.outdir(tmp_path) / runner.RUN_RESULT).read_text())
    assert res["ok"] and res["measured"]["steps"] > 0
    data = runner.collect([run], arch="cpu", precision="f64", results_dir=tmp_path)
    assert data["passed"] is True and (tmp_path / "projectile" / "smoke.json").is_file()
    assert __import__("validation.run_one").run_one.main(["{not json"]) == 2


def test_runtime_hook_rejects_bad_values():
    with pytest.raises(ValueError, match="arch 'tpu' not allowed; allowed: cpu, gpu"):
        runtime.check("tpu", "f64")
    with pytest.raises(ValueError, match="precision 'f16' not allowed; allowed: f32, f64"):
        runtime.check("cpu", "f16")


# -- command line ----------------------------------------------------------------------------------


@pytest.fixture
def toy_env(monkeypatch):
    monkeypatch.setenv(registry.EXTRA_ENV, TOY_PATH)


def test_cli_exit_0_when_all_pass(toy_env, tmp_path, capsys):
    assert cli.main(["projectile", "--tier", "smoke", "--results-dir", str(tmp_path), "-q"]) == 0
    assert "projectile/smoke" in capsys.readouterr().out
    assert (tmp_path / "projectile" / "smoke.json").is_file()


def test_cli_exit_1_when_a_metric_fails(toy_env, tmp_path, capsys):
    args = ["projectile", "--tier", "smoke", "--set", "dt=0.1", "--results-dir", str(tmp_path), "-q"]
    assert cli.main(args) == 1  # Euler at dt = 0.1 s: |δT|/T ≈ 3.5 % > 2 %
    assert "FAIL" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, bad, allowed",
    [
        (["nope"], "'nope'", "projectile"),
        (["projectile", "--tier", "huge"], "'huge'", "smoke, ci, paper"),
        (["projectile", "--arch", "tpu"], "'tpu'", "cpu, gpu"),
        (["projectile", "--precision", "f16"], "'f16'", "f32, f64"),
        (["projectile", "--jobs", "0"], "'0'", "integer >= 1"),
        (["projectile", "--set", "speed=3"], "'speed'", "'v0', 'angle_deg'"),
        (["projectile", "--set", "v0"], "'v0'", "KEY=VALUE"),
        (["projectile", "--set", "dt=-1"], "dt=-1", "dt > 0"),
        (["projectile", "--sweep", "speed=1,2"], "'speed' in --sweep", "'v0', 'angle_deg'"),
        (["projectile", "--sweep", "dt=1e-3,-1"], "dt=-1", "dt > 0"),
        (["projectile", "--sweep", "v0="], "'v0='", "KEY=V1,V2"),
    ],
)
def test_cli_exit_2_on_bad_input(toy_env, tmp_path, capsys, argv, bad, allowed):
    assert cli.main([*argv, "--results-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert bad in err and allowed in err and "allowed" in err
    assert not (tmp_path / "projectile").exists()


def test_cli_lists_cases(toy_env, capsys):
    assert cli.main(["--list"]) == 0
    assert "projectile" in capsys.readouterr().out
    assert cli.main(["list"]) == 0
    assert "Goldstein" in capsys.readouterr().out


def test_cli_set_values_are_json_when_possible():
    assert cli.parse_sets(["a=1e-3", "b=true", "c=[0,-9.81]", "d=smooth", "e=x=y"]) == {
        "a": 1e-3,
        "b": True,
        "c": [0, -9.81],
        "d": "smooth",
        "e": "x=y",
    }


def test_validate_subparser_plugs_into_the_engine_cli():
    """The engine's parser owns --arch/--precision; values given before 'validate' must survive."""
    top = argparse.ArgumentParser()
    top.add_argument("--arch", default="cpu")
    top.add_argument("--precision", default="f64")
    cli.add_validate_parser(top.add_subparsers(dest="command"))
    args = top.parse_args(["--arch", "gpu", "validate", "projectile", "--set", "v0=3", "--tier", "smoke"])
    assert args.func is cli.run_validate and args.arch == "gpu" and args.precision == "f64"
    assert args.cases == ["projectile"] and args.sets == ["v0=3"] and args.tier == "smoke"
    args = top.parse_args(["validate", "--precision", "f32"])
    assert args.precision == "f32" and args.arch == "cpu"
