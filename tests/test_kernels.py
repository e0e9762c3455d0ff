import numpy as np
import pytest
import taichi as ti
from scipy.integrate import quad

from taichi_isph import kernels


@pytest.mark.parametrize("dim", [2, 3])
def test_normalisation_by_quadrature(dim):
    h = 1.7e-5
    shell = 2 * np.pi if dim == 2 else 4 * np.pi
    integral = quad(lambda r: shell * r ** (dim - 1) * float(kernels.w_np(r, h, dim)), 0, 2 * h,
                    epsabs=0, epsrel=1e-13)[0]
    assert abs(integral - 1.0) < 1e-10


@pytest.mark.parametrize("dim", [2, 3])
def test_gradient_matches_finite_differences(dim):
    rng = np.random.default_rng(1)
    h, eps = 1.0, 1e-6
    for r_ij in rng.uniform(-1.9, 1.9, size=(20, dim)) / np.sqrt(dim):
        grad = kernels.grad_w_np(r_ij, h, dim)
        fd = np.array([(kernels.w_np(np.linalg.norm(r_ij + eps * e), h, dim)
                        - kernels.w_np(np.linalg.norm(r_ij - eps * e), h, dim)) / (2 * eps)
                       for e in np.eye(dim)])
        np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("dim,h_over_dx", [(2, 1.5), (2, 2.0), (3, 1.5), (3, 2.0)])
def test_gradient_sum_vanishes_on_full_lattice(dim, h_over_dx):
    dx = 1.0
    g = np.arange(-5, 6) * dx
    pts = np.stack(np.meshgrid(*([g] * dim), indexing="ij"), -1).reshape(-1, dim)
    total = (dx**dim * kernels.grad_w_np(-pts, h_over_dx * dx, dim)).sum(axis=0)  # r_ij = x_i − x_j, x_i = 0
    assert np.abs(total).max() < 1e-14


def test_taichi_kernel_matches_numpy_twin(ti_cpu):
    h, dim = 1.3, 3
    r = np.linspace(0, 2.2 * h, 57)
    a_d = kernels.alpha(dim, h)
    out = ti.field(float, (2, len(r)))
    rf = ti.field(float, len(r))
    rf.from_numpy(r)

    @ti.kernel
    def fill():
        for k in range(len(r)):
            out[0, k] = kernels.w(rf[k], h, a_d)
            out[1, k] = kernels.dw_dr(rf[k], h, a_d)

    fill()
    np.testing.assert_allclose(out.to_numpy()[0], kernels.w_np(r, h, dim), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(out.to_numpy()[1], kernels.dw_dr_np(r, h, dim), rtol=1e-13, atol=1e-15)
