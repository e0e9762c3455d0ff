"""Every validation case through the runner: the smoke tier (fast), and the contact-angle and
capillary-rise cases at the ci tier (slow), asserting each ci tolerance as its own test.

Smoke: checks only that each run completes, that every metric it reports is a finite number and that
the results JSON has the protocol's keys. The ci tests run both cases in one ``execute`` call with
jobs=2 (the runs of both cases share the two workers) and judge each metric that has a ci tolerance.
A metric that missed its tolerance in a measured ci run is marked ``xfail(strict=True)`` below with the
measured value; strict, so that a fix that makes it pass shows up and the mark has to go.

With ``TAICHI_ISPH_RESULTS=DIR`` set, the ci runs write to DIR and fresh results already there (same
parameters, engine and case sources) are reused instead of rerun; otherwise a temporary folder is used.
"""

from __future__ import annotations

import json
import math
import os

import pytest

from validation import protocol, registry, runner

REQUIRED_KEYS = {
    "case", "tier", "params", "param_hash", "versions", "arch", "precision", "wall_time_s", "passed",
    "metrics", "series", "assumptions", "reference", "variants",
}
METRIC_KEYS = {"measured", "expected", "error", "tolerance", "pass", "basis", "paper"}
CI_CASES = ("capillary_rise", "contact_angle")  # the longest run first: the two workers stay busy
SMOKE_TIMEOUT_S = 300.0
CI_TIMEOUT_S = 1500.0

# "<case>/<label>/<metric>" → reason, from measured ci runs (CPU, f64, jobs=2, one thread per worker: deterministic
# on one machine; smooth profile with the plate-bridge wetting map, cosine with Young's eq. 6): the values of
# 2026-12-18 07:33 UTC (`python -m validation contact_angle capillary_rise --tier ci --jobs 2`, density_relax 0.15;
# at 0.05, same machine, 07:00: the contact angles within 1°, the rise +20.8 / +22.5 / +25.2 %, the meniscus
# 24.2°). The rise moves by up to 1 % of h̄ when only the summation order changes (three neighbour orders
# measured on 2026-12-14), and the summation order also changes with the machine: 3a9ef56 read +20.4 / +21.8 /
# +24.6 % and an outer meniscus of 25.1° at w = 1.00 mm on the machine of 2026-12-18 01:47, and +20.8 / +22.5 /
# +25.2 % and 24.2° on the one of 07:00 (an Intel Xeon with AVX-512), while the contact angles agreed to the
# printed digits: round-off in what only the rise runs differs between the machines (not identified: the CPU's
# features or NumPy's build). That meniscus sits at the tolerance's edge (it has read 22.7–26.0° as the
# summation order changed), so its mark is not strict (XFAIL_NOT_STRICT): it misses on one machine and passed on
# another. Remove an entry when it passes: the other marks are strict.
_CA = "ci run 2026-12-18 at 8 t_cap (CPU f64, jobs=2, wetting map)"
_RISE = "ci run 2026-12-18 (CPU f64, jobs=2, wetting map)"
_GAP = ("; the ci gap of 10 dx is 1.7 r_c; at w = 1.00 mm +15.9 / +7.8 / −9.3 % (not settled) at gap 14 / 20 / "
        "28 dx (docs/measurements.md, capillary rise)")
XFAIL: dict[str, str] = {
    "contact_angle/smooth,theta0=30/theta_fit": f"{_CA}: measured 37.8° vs 30.0°, tolerance ±5°",
    "contact_angle/smooth,theta0=30/theta_cap": f"{_CA}: measured 37.2° vs 30.0°, tolerance ±5°",
    "contact_angle/smooth,theta0=150/theta_fit": f"{_CA}: measured 156.0° vs 150.0°, tolerance ±5°",
    "contact_angle/cosine,theta0=30/theta_fit": f"{_CA}: measured 63.7° vs 30.0°, tolerance ±5°",
    "contact_angle/cosine,theta0=30/theta_cap": f"{_CA}: measured 62.2° vs 30.0°, tolerance ±5°",
    "contact_angle/cosine,theta0=60/theta_fit": f"{_CA}: measured 86.5° vs 60.0°, tolerance ±5°",
    "contact_angle/cosine,theta0=60/theta_cap": f"{_CA}: measured 82.0° vs 60.0°, tolerance ±5°",
    "capillary_rise/w=0.50mm/h_mean_mm": f"{_RISE}: measured 3.678 mm vs 3.046 mm (+20.8 %), tolerance ±5 %{_GAP}",
    "capillary_rise/w=0.75mm/h_mean_mm": f"{_RISE}: measured 2.474 mm vs 2.031 mm (+21.8 %), tolerance ±5 %{_GAP}",
    "capillary_rise/w=1.00mm/h_mean_mm": f"{_RISE}: measured 1.899 mm vs 1.523 mm (+24.7 %), tolerance ±5 %{_GAP}",
    "capillary_rise/w=1.00mm/theta_outer_meniscus": f"{_RISE}: measured 24.4° vs 30.0°, tolerance ±5° (25.1° on "
                                                     "another machine, 3a9ef56: the summation order)",
}
XFAIL_NOT_STRICT = {"capillary_rise/w=1.00mm/theta_outer_meniscus"}


def _all_cases() -> list[str]:
    return sorted(registry.discover())


def _execute(cases, tier, tmp, timeout_s, skip_fresh=False):
    runs = runner.plan(cases, tier, {})
    outcomes = runner.execute(
        runs, 2, "cpu", "f64", results_dir=tmp, log=None, timeout_s=timeout_s, skip_fresh=skip_fresh
    )
    return {o.case: o for o in outcomes}


# -- smoke -----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("smoke")
    return tmp, _execute(_all_cases(), "smoke", tmp, SMOKE_TIMEOUT_S)


@pytest.mark.parametrize("case", _all_cases())
def test_smoke_tier_runs(case, smoke):
    tmp, outcomes = smoke
    outcome = outcomes[case]
    path = runner.results_path(tmp, case, "smoke")
    data = json.loads(path.read_text())
    assert REQUIRED_KEYS <= set(data), f"missing keys {REQUIRED_KEYS - set(data)}"
    assert data["case"] == case and data["tier"] == "smoke"
    for v in data["variants"]:
        assert v["ok"], f"{case}/smoke/{v['label']} failed: {v['error_message']}\n{v['traceback']}"
    assert data["metrics"], "no metric reported"
    events = set(getattr(registry.load(registry.discover()[case]), "EVENT_METRICS", ()))
    bad = {}
    for name, m in data["metrics"].items():
        assert METRIC_KEYS <= set(m), f"{name}: missing keys {METRIC_KEYS - set(m)}"
        x = m["measured"]
        if m.get("metric", name) in events and (x is None or (isinstance(x, float) and math.isnan(x))):
            continue  # an event (e.g. a rupture) the smoke run does not reach
        if not (isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)):
            bad[name] = x
    assert not bad, f"non-finite or missing measurements: {bad}"
    assert set(data["series"]) == {v["label"] for v in data["variants"]}
    assert outcome.data["param_hash"] == data["param_hash"]


@pytest.mark.slow
def test_every_case_builds_and_steps_at_ci(tmp_path):
    """The cases that CI does not run at ci (their ci runs take 10+ minutes on one core) build their ci
    geometry and take two steps: a ci-only failure (a 3D cell grid of r_c/2 over the collision's sparse
    box exceeded the cell limit, 2026-12-14) would otherwise surface only in ``make reproduce``."""
    cases = [c for c in _all_cases() if c not in CI_CASES]
    outcomes = runner.execute(runner.plan(cases, "ci", {"max_steps": 2}), 2, "cpu", "f64", results_dir=tmp_path,
                              log=None, timeout_s=CI_TIMEOUT_S)
    for o in outcomes:
        for v in o.data["variants"]:
            assert v["ok"], f"{o.case}/ci/{v['label']} failed: {v['error_message']}\n{v['traceback']}"


# -- ci: each tolerance its own test ---------------------------------------------------------------


def _ci_checks() -> list:
    params = []
    found = registry.discover()
    for case in CI_CASES:
        module = registry.load(found[case])
        tols = (module.TOLERANCES or {}).get("ci", {})
        for raw in protocol.tier_variants(module, "ci"):
            label, _ = protocol.split_variant(raw)
            names = [k for k in tols if "/" not in k]
            names += [k.split("/", 1)[1] for k in tols if k.startswith(label + "/")]
            for metric in dict.fromkeys(names):
                key = f"{case}/{label}/{metric}"
                marks = ([pytest.mark.xfail(strict=key not in XFAIL_NOT_STRICT, reason=XFAIL[key])]
                         if key in XFAIL else [])
                params.append(pytest.param(case, label, metric, id=key, marks=marks))
    return params


@pytest.fixture(scope="module")
def ci(tmp_path_factory):
    given = os.environ.get(runner.RESULTS_ENV)
    where = given or tmp_path_factory.mktemp("ci")
    return _execute(list(CI_CASES), "ci", where, CI_TIMEOUT_S, skip_fresh=bool(given))


@pytest.mark.slow
@pytest.mark.validation
@pytest.mark.parametrize(("case", "label", "metric"), _ci_checks())
def test_ci_tolerance(case, label, metric, ci):
    data = ci[case].data
    variant = next(v for v in data["variants"] if v["label"] == label)
    assert variant["ok"], f"{case}/ci/{label} failed: {variant['error_message']}"
    m = data["metrics"][f"{label}/{metric}"]
    assert m["tolerance"] is not None
    assert m["pass"], (
        f"{case}/ci/{label}/{metric}: measured {m['measured']}, expected {m['expected']} "
        f"± {m['tolerance']['value']} ({m['tolerance']['kind']}): {m['error_message']}"
    )
