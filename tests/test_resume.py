"""Resumable runs (taichi_isph.resume): a run killed mid-way and started again on its folder gives the
uninterrupted run exactly; the validation cases keep such a folder (contact_angle: every checkpoint_tcap)."""

import json

import numpy as np
import pytest
from conftest import dies_at_call

from taichi_isph import scenarios
from taichi_isph.resume import CHECKPOINT, PROGRESS, WorkFolder
from validation._common import FRAMES_DIR


def _drop():
    return scenarios.free_drop(dim=2, radius_dx=6, shape="ellipse", eps=0.2)


def _run(work, kill_at=None, steps=12):
    """A small oscillating drop for ``steps`` steps, sampled every 1e-6 s (≈ 2.7 steps: its centre of mass and
    x-extent); the sample numbered ``kill_at`` raises KeyboardInterrupt, as a killed job stops mid-run."""
    sim = work.start(lambda: (_drop(), {"note": "ellipse"}))
    calls = [len(work.times)]

    def sample(s):
        calls[0] += 1
        if calls[0] == kill_at:
            raise KeyboardInterrupt("killed")
        x = s.liquid_positions()
        return {"xc": float(x[:, 0].mean()), "width": float(np.ptp(x[:, 0]))}

    sim.run(1.0, [work.observer(1e-6, sample)], max_steps=steps - sim.steps, progress=False)
    return sim


def test_killed_run_resumes_to_the_uninterrupted_result(ti_cpu, tmp_path):
    whole = WorkFolder(None, {"case": "drop"})
    sim_whole = _run(whole)
    work = WorkFolder(tmp_path / "w", {"case": "drop"}, checkpoint_samples=2)
    with pytest.raises(KeyboardInterrupt):
        _run(work, kill_at=4)  # after the checkpoint at the 2nd sample, before the one at the 4th
    saved = json.loads((tmp_path / "w" / PROGRESS).read_text())
    assert len(saved["times"]) == 2 and (tmp_path / "w" / CHECKPOINT).exists()
    again = WorkFolder(tmp_path / "w", {"case": "drop"}, checkpoint_samples=2)
    sim = _run(again)
    assert again.resumed_from == pytest.approx(saved["times"][-1], rel=0, abs=0)
    assert again.extra == {"note": "ellipse"}
    assert again.times == whole.times and again.series == whole.series  # bit for bit
    assert sim.steps == sim_whole.steps
    np.testing.assert_array_equal(sim.state()["x"], sim_whole.state()["x"])
    again.finish()
    assert not (tmp_path / "w" / CHECKPOINT).exists() and not (tmp_path / "w" / PROGRESS).exists()


def test_a_folder_of_another_run_is_refused_or_replaced(ti_cpu, tmp_path):
    work = WorkFolder(tmp_path, {"case": "drop", "eps": 0.2}, checkpoint_samples=1)
    _run(work, steps=3)
    with pytest.raises(ValueError, match=r"holds the run .*allowed: a work folder of"):
        WorkFolder(tmp_path, {"case": "drop", "eps": 0.3}).start(lambda: (_drop(), {}))
    other = WorkFolder(tmp_path, {"case": "drop", "eps": 0.3}, replace_other=True)
    other.start(lambda: (_drop(), {}))
    assert other.resumed_from is None and other.times == []
    with pytest.raises(ValueError, match="checkpoint_samples=-1; allowed: >= 0"):
        WorkFolder(tmp_path, {}, checkpoint_samples=-1)


def test_contact_angle_case_resumes_in_its_run_folder(ti_cpu, tmp_path, monkeypatch):
    """The case's run folder keeps the resumable state every checkpoint_tcap; a run killed at its 5th sample and
    started again gives the metrics of the uninterrupted run, and the finished run leaves no checkpoint."""
    from validation import contact_angle as ca

    p = ca.Params(dim=2, radius_dx=8.0, t_end_tcap=0.1, sample_tcap=0.01, checkpoint_tcap=0.02, theta0=60.0)
    whole = ca.simulate(p, tmp_path / "whole", None)
    real = ca.measure
    monkeypatch.setattr(ca, "measure", dies_at_call(5, real))
    with pytest.raises(KeyboardInterrupt):
        ca.simulate(p, tmp_path / "run", None)
    monkeypatch.setattr(ca, "measure", real)
    assert (tmp_path / "run" / CHECKPOINT).exists()
    resumed = ca.simulate(p, tmp_path / "run", None)
    assert resumed["resume"]["resumed_from_t_s"] > 0 and whole["resume"]["resumed_from_t_s"] is None
    assert resumed["metrics"] == whole["metrics"]
    assert not (tmp_path / "run" / CHECKPOINT).exists() and not (tmp_path / "run" / PROGRESS).exists()
    with pytest.raises(ValueError, match=r"checkpoint_tcap=0.001 not allowed; allowed: 0 \(none\) or "):
        ca.Params(checkpoint_tcap=0.001)


def test_a_run_folder_keeps_only_a_killed_runs_state_for_its_next_start(tmp_path):
    from validation.runner import LOG_FILE, clear_run_folder

    for name in (CHECKPOINT, PROGRESS, LOG_FILE, "run_result.json", "final.npz"):
        (tmp_path / name).write_text("x")
    (tmp_path / "frames").mkdir()
    (tmp_path / FRAMES_DIR).mkdir()  # the VTU series: the resumed run goes on with it
    clear_run_folder(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([CHECKPOINT, PROGRESS, LOG_FILE, FRAMES_DIR])
    (tmp_path / PROGRESS).unlink()  # no resumable state: everything goes
    clear_run_folder(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_capillary_rise_case_resumes_in_its_run_folder(ti_cpu, tmp_path, monkeypatch):
    """The same for the rise (the smoke tier's reservoir, 30 steps, a checkpoint at every sample): killed at its
    3rd sample, started again, it gives the uninterrupted run's metrics."""
    from validation import capillary_rise as cr

    p = cr.Params(**{**cr.TIERS["smoke"], "samples": 10}, checkpoint_samples=1)
    whole = cr.simulate(p, tmp_path / "whole", None)
    real = cr.measure
    monkeypatch.setattr(cr, "measure", dies_at_call(4, real))  # its first call measures the start's reservoir level
    with pytest.raises(KeyboardInterrupt):
        cr.simulate(p, tmp_path / "run", None)
    monkeypatch.setattr(cr, "measure", real)
    resumed = cr.simulate(p, tmp_path / "run", None)
    assert resumed["resume"]["resumed_from_t_s"] > 0
    assert resumed["metrics"] == whole["metrics"]
    assert not (tmp_path / "run" / CHECKPOINT).exists()


def test_collision_case_resumes_from_relaxation_and_from_the_collision(ti_cpu, tmp_path, monkeypatch):
    """The collision (grains held while the drop relaxes, then launched): killed once while relaxing and once
    after the launch, started again each time, it gives the uninterrupted run's metrics, series, Fig. 4
    snapshots and VTU frames; the grains' state comes back from the checkpoint."""
    from validation import collision as co

    p = co.Params(**{**co.TIERS["smoke"], "max_steps": 40, "relax_tcap": 0.1, "sample_dt": 0.02e-6,
                     "checkpoint_samples": 2, "vtu_frames": 4})
    whole = co.simulate(p, tmp_path / "whole", None)
    run, real_save = tmp_path / "run", WorkFolder.save
    monkeypatch.setattr(WorkFolder, "save", dies_at_call(2, real_save))  # the 2nd relaxation checkpoint
    with pytest.raises(KeyboardInterrupt):
        co.simulate(p, run, None)
    saved = json.loads((run / PROGRESS).read_text())
    assert saved["times"] == [] and "t_launch" not in saved["extra"]  # killed while relaxing
    monkeypatch.setattr(WorkFolder, "save", real_save)
    real = co.classify
    monkeypatch.setattr(co, "classify", dies_at_call(7, real))  # after the checkpoint at the 6th sample
    with pytest.raises(KeyboardInterrupt):
        co.simulate(p, run, None)
    saved = json.loads((run / PROGRESS).read_text())
    assert len(saved["times"]) == 6 and "t_launch" in saved["extra"]
    monkeypatch.setattr(co, "classify", real)
    resumed = co.simulate(p, run, None)
    assert resumed["resume"]["resumed_from_t_s"] > 0
    np.testing.assert_equal(resumed["metrics"], whole["metrics"])  # NaN (no rupture in 40 steps) equal to NaN
    np.testing.assert_equal(resumed["series"], whole["series"])
    pvd = [(d / FRAMES_DIR / "particles.pvd").read_text() for d in (tmp_path / "whole", run)]
    assert pvd[0] == pvd[1] and pvd[0].count("<DataSet") == 2  # the frames at the launch and at the end
    assert not (run / CHECKPOINT).exists()


def test_drainage_case_resumes_in_its_run_folder(ti_cpu, tmp_path, monkeypatch):
    """The drainage (held grains, the drop falling onto them): killed at its 6th sample, started again, it gives
    the uninterrupted run's metrics and series, Fig. 6's panels included (chosen at the end from every sample)."""
    from validation import drainage as dr

    p = dr.Params(**{**dr.TIERS["smoke"], "max_steps": 40, "sample_dt": 0.2e-6, "checkpoint_samples": 2})
    whole = dr.simulate(p, tmp_path / "whole", None)
    real = dr.classify
    monkeypatch.setattr(dr, "classify", dies_at_call(6, real))
    with pytest.raises(KeyboardInterrupt):
        dr.simulate(p, tmp_path / "run", None)
    assert len(json.loads((tmp_path / "run" / PROGRESS).read_text())["times"]) == 4
    monkeypatch.setattr(dr, "classify", real)
    resumed = dr.simulate(p, tmp_path / "run", None)
    assert resumed["resume"]["resumed_from_t_s"] > 0
    np.testing.assert_equal(resumed["metrics"], whole["metrics"])
    np.testing.assert_equal(resumed["series"], whole["series"])
    assert whole["series"]["panels"]["launch"]["x_um"]  # the slices came through
