"""Storage order (Simulation.sort_by_cell, SimParams.reorder_every): sorting the particles by cell moves
memory, not physics. The canonical view (``state()``, in the order the particles were created in) of a run
that sorts every step equals that of a run that never sorts, to round-off (the pair sums add in another
order); a checkpoint resumes the sorted storage bit-identically; rigid-body particles keep their slots."""

import numpy as np

from taichi_isph import geometry, scenarios
from taichi_isph.particles import BODY, LIQUID
from taichi_isph.scenarios import drop_params
from taichi_isph.simulation import Simulation


def _shuffled_drop(reorder_every: int) -> Simulation:
    """An elliptic 2D drop created in random order (so that sorting has something to do)."""
    dx, R = 1e-5, 10e-5
    params = drop_params(2, 1.5 * R, dx, mu=1e-3, reorder_every=reorder_every)
    x = geometry.ellipsoid(np.asarray(params.domain_hi) / 2.0, [1.1 * R, R / 1.1], dx)
    x = x[np.random.default_rng(7).permutation(len(x))]
    return Simulation(params, x, np.full(len(x), LIQUID, np.int32))


def _close(a: dict, b: dict, rel: float) -> None:
    for key in ("x", "v", "p"):
        scale = np.abs(a[key]).max()
        assert scale > 0
        assert np.abs(a[key] - b[key]).max() <= rel * scale, key


def test_sorting_by_cell_changes_no_physics(ti_cpu):
    plain, sorted_ = _shuffled_drop(0), _shuffled_drop(1)
    for _ in range(25):
        plain.step()
        sorted_.step()
    ids = sorted_.particles.ids.to_numpy()[: sorted_.n]
    assert not np.array_equal(ids, np.arange(sorted_.n))  # the storage did move
    assert np.array_equal(plain.particles.ids.to_numpy()[: plain.n], np.arange(plain.n))
    sorted_.neighbours.sort(sorted_.particles.x, sorted_.n)
    in_cells = sorted_.neighbours.sorted.to_numpy()[: sorted_.n]
    # stored cell by cell, a step's motion aside: walking the cells in order steps through the storage one slot at a
    # time (0.93 of the steps here; 0.013 for the unsorted run). Not in_cells == arange: one particle that changed cell
    # shifts the index of every particle stored between its old and new place, so that fraction fell from > 0.9 to
    # 0.30 when only σ's calibration changed (2026-12-23).
    assert np.mean(np.diff(in_cells) == 1) > 0.8
    _close(plain.state(), sorted_.state(), 1e-9)


def test_sorted_storage_resumes_bit_identically(ti_cpu, tmp_path):
    ref = _shuffled_drop(3)
    for _ in range(16):
        ref.step()
    a = _shuffled_drop(3)
    for _ in range(7):
        a.step()
    a.save_checkpoint(tmp_path / "c.npz")
    b = Simulation.from_checkpoint(tmp_path / "c.npz")
    assert np.array_equal(b.particles.ids.to_numpy()[: b.n], a.particles.ids.to_numpy()[: a.n])
    for _ in range(9):
        b.step()
    sr, sb = ref.state(), b.state()
    for key in ("x", "v", "p"):
        np.testing.assert_array_equal(sb[key], sr[key], err_msg=key)


def test_rigid_body_particles_keep_their_slots(ti_cpu):
    def tank(every):
        return scenarios.immersed_grain(2.0 * 1000.0, radius_dx=5, width_dx=24, depth_dx=22, dx=1e-4, mu=1e-3,
                                        reorder_every=every)

    plain, sorted_ = tank(0), tank(1)
    kind0 = sorted_.particles.kind.to_numpy()[: sorted_.n]
    assert np.any(kind0 == BODY)
    for _ in range(20):
        plain.step()
        sorted_.step()
    kind = sorted_.particles.kind.to_numpy()[: sorted_.n]
    assert np.array_equal(kind == BODY, kind0 == BODY)
    ids = sorted_.particles.ids.to_numpy()[: sorted_.n]
    assert np.array_equal(ids[kind == BODY], np.flatnonzero(kind0 == BODY))
    assert not np.array_equal(ids, np.arange(sorted_.n))
    gp, gs = plain.bodies.state(), sorted_.bodies.state()
    assert np.abs(gp["u"]).max() > 0
    spin_scale = np.abs(gp["u"]).max() / gp["radius"].max()  # the grain hardly spins: ω is round-off of 0
    for key, scale in (("x", np.abs(gp["x"]).max()), ("u", np.abs(gp["u"]).max()), ("omega", spin_scale)):
        assert np.abs(gs[key] - gp[key]).max() <= 1e-9 * scale, key
    _close(plain.state(), sorted_.state(), 1e-9)
