"""runtime.init: serial loops (one-thread CPU runs) compile every top-level loop as a serial task."""

import numpy as np
import taichi as ti

from taichi_isph import runtime


def _chain(n: int) -> np.ndarray:
    a = ti.field(ti.i64, n)

    @ti.kernel
    def fill():
        for i in range(1, a.shape[0]):  # a loop-carried dependence: right only when the loop runs in order
            a[i] = a[i - 1] + i

    fill()
    return a.to_numpy()


def test_serial_loops_run_in_order_even_with_two_threads():
    try:
        runtime.init("cpu", "f64", threads=2, serial_loops=True)
        assert runtime.loops_serial()
        n = 1 << 20
        np.testing.assert_array_equal(_chain(n), np.cumsum(np.arange(n)))
    finally:
        runtime.init("cpu", "f64")


def test_serial_loops_default_on_with_one_thread_only():
    try:
        runtime.init("cpu", "f64", threads=1)
        assert runtime.loops_serial()
        runtime.init("cpu", "f64", threads=2)
        assert not runtime.loops_serial()
        runtime.init("cpu", "f64", threads=1, serial_loops=False)
        assert not runtime.loops_serial()
    finally:
        runtime.init("cpu", "f64")
