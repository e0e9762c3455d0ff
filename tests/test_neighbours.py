import numpy as np
import pytest
from scipy.spatial import cKDTree

from taichi_isph.neighbours import NeighbourList


def _search(points, lo, hi, periodic, radius, kernel_radius, deterministic=True, cap=200, reach=2):
    import taichi as ti

    n, dim = points.shape
    x = ti.Vector.field(dim, float, n)
    x.from_numpy(points)
    nl = NeighbourList(dim, n, lo, hi, periodic, radius, kernel_radius, cap, deterministic, reach=reach)
    nl.build(x, n)
    return nl, nl.to_numpy(n)


@pytest.mark.parametrize("reach", [1, 2, 3])
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("periodic_axes", [(), (0,), "all"])
def test_matches_brute_force_kdtree(ti_cpu, dim, periodic_axes, reach):
    rng = np.random.default_rng(dim * 7 + len(periodic_axes))
    L = np.array([1.0, 0.83, 0.95][:dim])  # 0.95: not a multiple of reach cells (grid_shape rounds down)
    periodic = [periodic_axes == "all" or a in periodic_axes for a in range(dim)]
    n = 1500 if dim == 2 else 2500
    pts = rng.uniform(0, 1, size=(n, dim)) * L
    radius, rk = 0.1, 0.06
    nl, lists = _search(pts, np.zeros(dim), L, periodic, radius, rk, reach=reach)
    boxsize = np.where(periodic, L, 10.0 * L.max())  # cKDTree wraps only with a box; large = open
    shift = np.where(periodic, 0.0, 2.0 * L.max())
    tree = cKDTree(pts + shift, boxsize=boxsize)
    for i in range(n):  # the stored lists: r < kernel_radius
        ref = set(tree.query_ball_point(pts[i] + shift, rk - 1e-12)) - {i}
        assert set(lists[i].tolist()) == ref
    # the cell walk of the pairwise force: r < radius
    import taichi as ti

    x = ti.Vector.field(dim, float, n)
    x.from_numpy(pts)
    counts = nl.count_within(x, n)
    ref = tree.query_ball_point(pts + shift, radius - 1e-12, return_length=True) - 1
    assert counts.tolist() == ref.tolist()


def test_kernel_radius_must_not_exceed_cell_radius(ti_cpu):
    with pytest.raises(ValueError, match="kernel_radius"):
        _search(np.zeros((1, 2)), [0, 0], [1, 1], [False, False], 0.1, 0.2)


def test_points_outside_open_box_are_still_found(ti_cpu):
    pts = np.array([[-0.5, 0.5], [-0.45, 0.5], [0.5, 0.5], [1.7, 1.7], [1.75, 1.72]])
    _, lists = _search(pts, [0, 0], [1, 1], [False, False], 0.1, 0.1)
    assert lists[0].tolist() == [1] and lists[3].tolist() == [4] and lists[2].size == 0


def test_overflow_raises_clear_error(ti_cpu):
    pts = np.random.default_rng(0).uniform(0, 0.05, size=(50, 2))
    with pytest.raises(OverflowError, match="neighbour_capacity=8"):
        _search(pts, [0, 0], [1, 1], [False, False], 0.1, 0.1, cap=8)


@pytest.mark.parametrize("reach,length,ok", [(1, 0.29, False), (1, 0.31, True), (2, 0.24, False), (2, 0.26, True)])
def test_periodic_axis_needs_enough_cells(ti_cpu, reach, length, ok):
    """2 reach + 1 cells of radius/reach: every neighbouring cell distinct after the wrap."""
    args = (np.zeros((1, 2)), [0, 0], [length, 1], [True, False], 0.1, 0.1)
    if ok:
        _search(*args, reach=reach)
    else:
        with pytest.raises(ValueError, match=f">= {2 * reach + 1} cells"):
            _search(*args, reach=reach)


def test_parallel_scatter_finds_the_same_sets(ti_cpu):
    pts = np.random.default_rng(5).uniform(0, 1, size=(1000, 3))
    _, a = _search(pts, np.zeros(3), np.ones(3), [True, False, True], 0.12, 0.08, deterministic=True)
    _, b = _search(pts, np.zeros(3), np.ones(3), [True, False, True], 0.12, 0.08, deterministic=False)
    assert all(set(u.tolist()) == set(v.tolist()) for u, v in zip(a, b, strict=True))


def test_rows_that_outgrow_their_room_are_refilled(ti_cpu):
    """The CSR rows are sized by the previous build's counts plus a slack: after the points crowd together
    (every count grows past that slack) the build repeats its pass and the lists stay exact."""
    import taichi as ti

    rng = np.random.default_rng(3)
    n, rk = 800, 0.06
    pts = rng.uniform(0, 1, size=(n, 2))
    x = ti.Vector.field(2, float, n)
    x.from_numpy(pts)
    nl = NeighbourList(2, n, [0, 0], [1, 1], [False, False], 0.1, rk, 60, True, reach=1)
    nl.build(x, n)
    assert nl.repeats == 1  # the first build has no counts to size the rows by
    nl.build(x, n)
    assert nl.repeats == 1  # unchanged positions fit the rows they sized
    crowded = 0.5 + 0.6 * (pts - 0.5)  # 2.8x the density: counts grow far beyond the slack
    x.from_numpy(crowded)
    nl.build(x, n)
    assert nl.repeats == 2
    tree = cKDTree(crowded)
    for i, row in enumerate(nl.to_numpy(n)):
        assert sorted(row.tolist()) == sorted(set(tree.query_ball_point(crowded[i], rk - 1e-12)) - {i})


def test_two_level_scans_match_numpy(ti_cpu):
    """The cell starts and the row starts are two-level prefix sums (blocks of SCAN_BLOCK entries): equal to
    NumPy's cumulative sums over several blocks and a partial last one, cells and rows alike."""
    import taichi as ti

    from taichi_isph.neighbours import SCAN_BLOCK

    rng = np.random.default_rng(11)
    n = 3 * SCAN_BLOCK + 17
    pts = rng.uniform(0, 1, size=(n, 2))
    x = ti.Vector.field(2, float, n)
    x.from_numpy(pts)
    nl = NeighbourList(2, n, [0, 0], [1, 1], [False, False], 0.02, 0.02, 40, True, reach=1)
    assert nl.total_cells > 2 * SCAN_BLOCK
    nl.build(x, n)
    nl.build(x, n)  # rows sized by the previous counts plus the slack
    counts = nl.cell_count.to_numpy()
    assert np.array_equal(nl.cell_start.to_numpy(), np.r_[0, np.cumsum(counts)])
    rows = nl.nn_kernel.to_numpy()[:n] + nl.slack
    assert np.array_equal(nl.row_start.to_numpy()[: n + 1], np.r_[0, np.cumsum(rows)])
    assert nl.used == rows.sum()


def test_sparse_domain_warns_with_the_cells_per_particle(ti_cpu):
    """A Simulation whose box would hold many cells per particle even with cells of the full interaction range
    warns, naming the count (each step passes over every cell: the wet collision's box of 40 R held 1,900 per
    particle until 2026-12-21); a snug box does not."""
    import warnings

    from taichi_isph import geometry
    from taichi_isph.params import SimParams
    from taichi_isph.particles import LIQUID
    from taichi_isph.simulation import Simulation

    dx = 1e-5
    x = geometry.ball((0.0, 0.0, 0.0), 5 * dx, dx)
    kind = np.full(len(x), LIQUID, np.int32)
    sparse = SimParams(dim=3, dx=dx, gravity=(0.0, 0.0, 0.0), domain_lo=(-400 * dx,) * 3, domain_hi=(400 * dx,) * 3,
                       periodic=(False,) * 3)
    with pytest.warns(UserWarning, match=r"sparse domain: the cell grid holds .* per particle"):
        Simulation(sparse, x, kind)
    snug = SimParams(dim=3, dx=dx, gravity=(0.0, 0.0, 0.0), domain_lo=(-12 * dx,) * 3, domain_hi=(12 * dx,) * 3,
                     periodic=(False,) * 3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Simulation(snug, x, kind)
