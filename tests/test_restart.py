"""Checkpoint and restart: a run stopped and resumed equals the uninterrupted run (CPU, 1e-10)."""

import numpy as np
import pytest

from taichi_isph import scenarios
from taichi_isph.io import load_checkpoint
from taichi_isph.simulation import Observer, Simulation, SimulationBlewUp


def _drop():
    return scenarios.free_drop(2, radius_dx=8, shape="ellipse", eps=0.1, mu=1e-3)


def test_restart_reproduces_uninterrupted_run(ti_cpu, tmp_path):
    ref = _drop()
    for _ in range(40):
        ref.step()
    a = _drop()
    for _ in range(20):
        a.step()
    a.save_checkpoint(tmp_path / "c.npz")
    b = Simulation.from_checkpoint(tmp_path / "c.npz")
    for _ in range(20):
        b.step()
    sr, sb = ref.state(), b.state()
    assert b.steps == ref.steps and abs(b.t - ref.t) <= 1e-12 * ref.t
    for key in ("x", "v", "p"):
        scale = np.abs(sr[key]).max()
        assert np.abs(sb[key] - sr[key]).max() <= 1e-10 * scale, key


def test_run_writes_pvd_series_and_checkpoint(ti_cpu, tmp_path):
    sim = _drop()
    seen = []
    dt0 = 20 * 3.7e-7
    sim.run(5 * dt0, [Observer(dt0, lambda s: seen.append(s.t))], output_dir=tmp_path, frame_every=2 * dt0,
            checkpoint_every=2 * dt0, progress=False)
    assert (tmp_path / "particles.pvd").exists() and len(list(tmp_path.glob("particles_*.vtu"))) >= 3
    assert (tmp_path / "checkpoint.npz").exists()
    assert len(seen) >= 5 and seen[0] == 0.0


def _grain_tank():
    from taichi_isph import scenarios as sc

    return sc.immersed_grain(2.0 * 1000.0, radius_dx=5, width_dx=24, depth_dx=22, dx=1e-4, mu=1e-3)


def test_restart_with_a_free_grain_reproduces_uninterrupted_run(ti_cpu, tmp_path):

    ref = _grain_tank()
    for _ in range(30):
        ref.step()
    a = _grain_tank()
    for _ in range(15):
        a.step()
    a.save_checkpoint(tmp_path / "g.npz")
    fresh = _grain_tank()  # the same set-up: its RigidBodies (unattached copy) is what a user rebuilds
    bodies = type(fresh.bodies)(fresh.bodies.grains)
    b = Simulation.from_checkpoint(tmp_path / "g.npz", bodies=bodies)
    for _ in range(15):
        b.step()
    gr, gb = ref.bodies.state(), b.bodies.state()
    assert np.abs(gr["u"]).max() > 0  # the grain did move
    for key in ("x", "u", "omega"):
        scale = max(np.abs(gr[key]).max(), 1e-30)
        assert np.abs(gb[key] - gr[key]).max() <= 1e-10 * scale, key
    sr, sb = ref.state(), b.state()
    for key in ("x", "v", "p"):
        scale = np.abs(sr[key]).max()
        assert np.abs(sb[key] - sr[key]).max() <= 1e-10 * scale, key


def test_grain_checkpoint_without_bodies_is_refused(ti_cpu, tmp_path):
    import pytest

    a = _grain_tank()
    a.step()
    a.save_checkpoint(tmp_path / "g.npz")
    with pytest.raises(ValueError, match="rigid grains"):
        Simulation.from_checkpoint(tmp_path / "g.npz")


def test_blow_up_stops_with_a_diagnostic_and_keeps_the_last_good_checkpoint(ti_cpu, tmp_path):
    """A particle kicked to 1e5 m/s (an unphysical state, as a runaway makes) collapses the CFL step below
    1e-3 × the capillary limit: the run stops at once, names the limit, and the checkpoint on disk is the
    last one written before the kick."""
    sim = _drop()
    dt0 = 20 * 3.7e-7
    t_kick = 6 * dt0
    kicked = []

    def kick(s):
        if s.t >= t_kick and not kicked:
            kicked.append(s.t)
            v = s.particles.v.to_numpy()
            v[0] = (1e5, 0.0)
            s.particles.v.from_numpy(v)

    with pytest.raises(SimulationBlewUp) as err:
        sim.run(20 * dt0, [Observer(dt0, kick)], output_dir=tmp_path, checkpoint_every=2 * dt0, progress=False)
    msg = str(err.value)
    assert "time step collapsed" in msg and "cfl limit" in msg and "last good checkpoint kept" in msg
    assert "rerun with dt_safety < 1" in msg
    assert sim.t < kicked[0] + dt0  # stopped at the first step after the kick, not thousands later
    arrays, meta = load_checkpoint(tmp_path / "checkpoint.npz")
    assert meta["t"] <= kicked[0] and np.abs(arrays["v"]).max() < 10.0
