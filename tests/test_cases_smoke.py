"""Every validation case through the runner: the smoke tier (fast), and the contact-angle, capillary-rise and
Laplace cases at the ci tier (slow), asserting each ci tolerance as its own test.

Smoke: checks only that each run completes, that every metric it reports is a finite number and that
the results JSON has the protocol's keys. The ci tests run the three cases in one ``execute`` call with
jobs=2 (their runs share the two workers), check that every run finished and judge each metric that has a ci
tolerance.
A metric that missed its tolerance in a measured ci run is marked ``xfail(strict=True)`` below with the
measured value; strict, so that a fix that makes it pass shows up and the mark has to go.

The ci tests run the subset of each ci tier named in ``CI_VARIANTS``; ``make reproduce`` runs the whole tier.
With ``TAICHI_ISPH_RESULTS=DIR`` set, the ci runs write to DIR/make-test and fresh results already there (same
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
CI_CASES = ("laplace", "capillary_rise", "contact_angle")  # the longest runs (3D drops, 2D drops, 0.50 mm) first
# The ci runs that `make test` makes, per case (None: every variant of its ci tier). The rest of each ci tier runs in
# `make reproduce`, judged by the same tolerances, red in the report where it misses. Chosen for the CI's 30 minutes
# (its CI of fef3e1d took 3816 s on a host that stole 50–80 % of the two cores, and the 2D bubbles hit the 1500 s
# limit): the issues' regressions (the contact angles 30–150° of the engine's profile, the three rise widths, σ on
# 2D and 3D drops), the paper's profile at 30° (where it pins: its known miss stays in every CI summary) and the
# cheap flat 2D slab (σ with no curvature). In `make reproduce` only (wall per run in that CI): the cosine profile at
# 60–150° (71–75 s each), the drops started as the θ0 cap (83–117 s), the 2D bubbles (> 1500 s), the 3D slab (1300 s).
CI_VARIANTS: dict[str, tuple | None] = {
    "capillary_rise": None,
    "contact_angle": tuple(f"smooth,theta0={t}" for t in (30, 60, 90, 120, 150)) + ("cosine,theta0=30",),
    "laplace": ("2d", "3d", "2d_planar"),
}
SMOKE_TIMEOUT_S = 1200.0  # a hang guard: the smoke runs are mostly Taichi set-up (a Simulation's build and first step
# 5 s of CPU on a quiet host, 15–66 s of wall under load; the Laplace variants build three each); 300 s until
# 2026-12-25, when the 2D bubbles hit it on a host stealing 50–80 % of the cores
CI_TIMEOUT_S = 3600.0  # a guard against a hung run, not a speed check: the longest ci run here (3D drops) took 726 s
# in the CI of fef3e1d while the host stole 50–80 % of the cores (the 2D bubbles, now in `make reproduce` only, hit
# the 1500 s of that time)

# "<case>/<label>/<metric>" → reason, from measured ci runs (CPU, f64, jobs=2, one thread per worker: deterministic on
# one machine; smooth profile with the plate-bridge wetting map, cosine with Young's eq. 6): the values of
# `python -m validation capillary_rise contact_angle laplace --tier ci --jobs 2` of 2026-12-23 with the 2D σ
# calibrated over drops and bubbles (docs/measurements.md, "Drops, bubbles and the flat interface"). The contact angles
# agree between machines to the printed digits; the rise runs differ between machines by up to 2 % of h̄ and 2° of
# its outer menisci, and the 2D Laplace slopes over R ≥ 21 dx by ±0.008 (drops) and ±0.016 (bubbles): the summation
# order (README limitation 6).
# A metric whose machines fall on both sides of its tolerance is in XFAIL_NOT_STRICT, its reason giving every value
# measured; a strict mark would turn red on the machines where it passes. Remove an entry when it passes everywhere.
# The misses of the runs left to `make reproduce` (the cosine profile at 60–150°, the 2D bubbles over R = 10–28 dx)
# are in README's results table and docs/measurements.md.
_CA = "ci run 2026-12-23 at 8 t_cap (CPU f64, jobs=2, Young's eq. 6 with the walls' pressure share)"
_LP = "ci run 2026-12-23 (CPU f64), the 2D κ from drops and bubbles of R = 20–30 dx"
XFAIL: dict[str, str] = {
    "contact_angle/cosine,theta0=30/theta_fit": f"{_CA}: measured 48.1° vs 30.0°, tolerance ±5°",
    "contact_angle/cosine,theta0=30/theta_cap": f"{_CA}: measured 45.6° vs 30.0°, tolerance ±5°",
    "laplace/2d/sigma_ratio": f"{_LP}: measured σ_eff/σ = 0.787 over drops of R = 10, 15, 21, 24, 28 dx, tolerance "
                              "±0.03: convex drops below ≈ 2.5 r_c read the planar σ low (R·Δp = 0.87 σ at R = 10 dx "
                              "= 1.7 r_c, 0.96 σ at 15 dx); there the drop has no flat bulk and its centre pressure "
                              "depends on the probe (docs/measurements.md, 2026-12-21)",
    "laplace/2d/sigma_ratio_large": f"{_LP}: measured 0.956 over drops of R = 21, 24, 28 dx (per drop 0.996 / 1.012 / "
                                    "1.009 against the calibration's P0), tolerance ±0.03; on the machine of "
                                    "2026-12-24 0.971 (passes by 0.001; 1.000 / 1.007 / 1.010) and 0.963 with "
                                    "fast_math off: the slope over so narrow a range of 1/R moves by ±0.008 with the "
                                    "summation order (not strict). The bubbles of the same radii read 1.017 and the "
                                    "flat slab 0.995: a correction odd in the curvature, 6 % between the two signs "
                                    "at 3.5–4.7 r_c (docs/measurements.md, 2026-12-23)",
    "capillary_rise/w=0.50mm/theta_outer_meniscus": "ci run 2026-12-24 (CPU f64, jobs=2): measured 24.67° on the "
                                                    "outer faces (here and on the CI machine, to the bit), 24.82° "
                                                    "with fast_math off, 26.7° on the machine of 2026-12-23; "
                                                    "tolerance 30 ± 5°: a single-wall meniscus 9 dx tall reads the "
                                                    "map's 30° low (README limitation 2) and at the tolerance's edge "
                                                    "the machine's round-off decides (not strict)",
    "laplace/3d/sigma_ratio": "ci run 2026-12-24 (CPU f64), the 3D κ from cylinders and cylindrical voids of R = "
                              "18–26 dx: measured σ_eff/σ = 1.801 over R = 6, 8, 12 dx (1–2 r_c; per drop 1.336 / "
                              "1.052 / 0.872), tolerance ±0.05: drops below 3 r_c have no flat bulk; with a κ fitted "
                              "to R = 7–11 dx (until 2026-12-21) this range read 1.032 but every drop ≥ 3 r_c read σ "
                              "0.55 of the target, and a 3D drop's oscillation 0.60–0.65 (docs/measurements.md, the "
                              "3D σ calibration)",
}
XFAIL_NOT_STRICT: set[str] = {
    "laplace/2d/sigma_ratio_large",
    "capillary_rise/w=0.50mm/theta_outer_meniscus",
}


def _all_cases() -> list[str]:
    return sorted(registry.discover())


def _execute(cases, tier, tmp, timeout_s, skip_fresh=False, labels=None):
    runs = runner.plan(cases, tier, {})
    if labels is not None:
        runs = [r for r in runs if labels.get(r.case) is None or r.label in labels[r.case]]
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


def _tier_labels(case: str) -> list[str]:
    """The labels of ``case``'s ci runs, in the tier's order."""
    module = registry.load(registry.discover()[case])
    return list(dict.fromkeys(protocol.split_variant(raw)[0] for raw in protocol.tier_variants(module, "ci")))


def _ci_labels(case: str) -> list[str]:
    """The labels of ``case``'s ci runs that `make test` makes (CI_VARIANTS), in the tier's order."""
    chosen = CI_VARIANTS[case]
    return [lb for lb in _tier_labels(case) if chosen is None or lb in chosen]


def _ci_checks() -> list:
    params = []
    found = registry.discover()
    for case in CI_CASES:
        module = registry.load(found[case])
        tols = (module.TOLERANCES or {}).get("ci", {})
        for label in _ci_labels(case):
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
    where = os.path.join(given, "make-test") if given else tmp_path_factory.mktemp("ci")  # a subset of the tier:
    # never over the full tier's results files that `make reproduce` writes there
    return _execute(list(CI_CASES), "ci", where, CI_TIMEOUT_S, skip_fresh=bool(given), labels=CI_VARIANTS)


def _ci_variants() -> list:
    return [pytest.param(case, label, id=f"{case}/{label}") for case in CI_CASES for label in _ci_labels(case)]


@pytest.mark.slow
@pytest.mark.validation
@pytest.mark.parametrize(("case", "label"), _ci_variants())
def test_ci_variant_completed(case, label, ci):
    """Every ci run finished (no crash, no timeout), whatever its metrics read: never under an xfail mark, so that a
    run that timed out cannot pass as a metric's expected failure (the CI of fef3e1d: the 2D bubbles hit the
    1500 s limit and their two strict xfails 'failed' as expected)."""
    variant = next(v for v in ci[case].data["variants"] if v["label"] == label)
    assert variant["ok"], f"{case}/ci/{label} failed: {variant['error_message']}"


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


def test_ci_variants_name_real_runs():
    """A mistyped label in CI_VARIANTS would silently drop a run from CI."""
    for case, chosen in CI_VARIANTS.items():
        labels = set(_tier_labels(case))
        assert chosen is None or set(chosen) <= labels, (case, sorted(set(chosen) - labels))


def test_xfail_marks_name_real_ci_metrics():
    """A mistyped key would mark nothing (XFAIL) or make a strict mark lax (XFAIL_NOT_STRICT)."""
    ids = {p.id for p in _ci_checks()}
    assert set(XFAIL) <= ids, sorted(set(XFAIL) - ids)
    assert XFAIL_NOT_STRICT <= set(XFAIL), sorted(XFAIL_NOT_STRICT - set(XFAIL))
