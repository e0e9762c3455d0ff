"""The capillary rise's run-until-flat option (validation/capillary_rise.py, ``t_max``): the paper tier goes on past
its shortest time, in quarters of it, until the mean height's drift is within ``settle_drift`` or ``t_max``."""

import pytest

from validation import capillary_rise as cr

SMOKE = {k: v for k, v in cr.TIERS["smoke"].items() if k not in ("max_steps", "t_end", "samples")}


@pytest.mark.parametrize("settle_drift, goes_on", [(1e-12, True), (0.99, False)])
def test_rise_runs_on_until_flat_or_t_max(ti_cpu, tmp_path, settle_drift, goes_on):
    t_end = 2e-3  # ≈ 27 steps of the smoke geometry (Δt ≈ 7e-5 s)
    p = cr.Params(**SMOKE, t_end=t_end, t_max=2 * t_end, samples=8, settle_drift=settle_drift)
    out = cr.simulate(p, tmp_path, None)
    t = out["metrics"]["t_end_s"]
    if goes_on:  # never flat to 1e-12: it runs to t_max, and keeps sampling on the same schedule
        assert t >= 2 * t_end
        assert len(out["series"]["t"]) >= 16
    else:  # flat to 99 % at once: it stops at t_end
        assert t_end <= t < 1.5 * t_end


def test_t_max_shorter_than_t_end_is_rejected():
    with pytest.raises(ValueError, match="t_max"):
        cr.Params(t_end=0.2, t_max=0.1)
