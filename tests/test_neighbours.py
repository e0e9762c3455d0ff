import numpy as np
import pytest
from scipy.spatial import cKDTree

from taichi_isph.neighbours import NeighbourList


def _search(points, lo, hi, periodic, radius, kernel_radius, deterministic=True, cap=200):
    import taichi as ti

    n, dim = points.shape
    x = ti.Vector.field(dim, float, n)
    x.from_numpy(points)
    nl = NeighbourList(dim, n, lo, hi, periodic, radius, kernel_radius, cap, deterministic)
    nl.build(x, n)
    return nl, nl.to_numpy(n)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("periodic_axes", [(), (0,), "all"])
def test_matches_brute_force_kdtree(ti_cpu, dim, periodic_axes):
    rng = np.random.default_rng(dim * 7 + len(periodic_axes))
    L = np.array([1.0, 0.8, 0.9][:dim])
    periodic = [periodic_axes == "all" or a in periodic_axes for a in range(dim)]
    n = 1500 if dim == 2 else 2500
    pts = rng.uniform(0, 1, size=(n, dim)) * L
    radius, rk = 0.1, 0.06
    _, lists = _search(pts, np.zeros(dim), L, periodic, radius, rk)
    boxsize = np.where(periodic, L, 10.0 * L.max())  # cKDTree wraps only with a box; large = open
    shift = np.where(periodic, 0.0, 2.0 * L.max())
    tree = cKDTree(pts + shift, boxsize=boxsize)
    for i in range(n):
        ref = set(tree.query_ball_point(pts[i] + shift, radius - 1e-12)) - {i}
        assert set(lists[i].tolist()) == ref


def test_kernel_neighbours_come_first(ti_cpu):
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 1, size=(800, 2))
    nl, lists = _search(pts, [0, 0], [1, 1], [False, False], 0.1, 0.05)
    nk = nl.nn_kernel.to_numpy()
    for i in range(len(pts)):
        d = np.linalg.norm(pts[lists[i]] - pts[i], axis=1)
        assert np.all(d[: nk[i]] < 0.05) and np.all(d[nk[i]:] >= 0.05)


def test_points_outside_open_box_are_still_found(ti_cpu):
    pts = np.array([[-0.5, 0.5], [-0.45, 0.5], [0.5, 0.5], [1.7, 1.7], [1.75, 1.72]])
    _, lists = _search(pts, [0, 0], [1, 1], [False, False], 0.1, 0.1)
    assert lists[0].tolist() == [1] and lists[3].tolist() == [4] and lists[2].size == 0


def test_overflow_raises_clear_error(ti_cpu):
    pts = np.random.default_rng(0).uniform(0, 0.05, size=(50, 2))
    with pytest.raises(OverflowError, match="max_neighbours=8"):
        _search(pts, [0, 0], [1, 1], [False, False], 0.1, 0.1, cap=8)


def test_periodic_axis_needs_three_cells(ti_cpu):
    with pytest.raises(ValueError, match=">= 3 cells"):
        _search(np.zeros((1, 2)), [0, 0], [0.25, 1], [True, False], 0.1, 0.1)


def test_parallel_scatter_finds_the_same_sets(ti_cpu):
    pts = np.random.default_rng(5).uniform(0, 1, size=(1000, 3))
    _, a = _search(pts, np.zeros(3), np.ones(3), [True, False, True], 0.12, 0.08, deterministic=True)
    _, b = _search(pts, np.zeros(3), np.ones(3), [True, False, True], 0.12, 0.08, deterministic=False)
    assert all(set(u.tolist()) == set(v.tolist()) for u, v in zip(a, b))
