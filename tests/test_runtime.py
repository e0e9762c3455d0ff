"""runtime.init: serial loops. One thread compiles every top-level loop as a serial task ("all"); more threads
keep the thread pool for the loops that walk neighbours and run the light ones inline ("light")."""

import ast
import textwrap

import numpy as np
import pytest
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


@pytest.mark.parametrize("mode", ["all", "light"])
def test_serial_loops_run_in_order_even_with_two_threads(mode):
    try:
        runtime.init("cpu", "f64", threads=2, serial_loops=mode)
        assert runtime.loops_serial() == mode
        n = 1 << 20
        np.testing.assert_array_equal(_chain(n), np.cumsum(np.arange(n)))  # light: the chain has no inner loop
    finally:
        runtime.init("cpu", "f64")


def test_serial_loops_default_all_with_one_thread_light_with_more():
    try:
        runtime.init("cpu", "f64", threads=1)
        assert runtime.loops_serial() == "all"
        runtime.init("cpu", "f64", threads=2)
        assert runtime.loops_serial() == "light"
        runtime.init("cpu", "f64", threads=1, serial_loops=False)
        assert runtime.loops_serial() == "none"
        with pytest.raises(ValueError, match="serial_loops='some' not allowed"):
            runtime.init("cpu", "f64", serial_loops="some")
    finally:
        runtime.init("cpu", "f64")


def _walk(k0, k1):  # a function with a runtime loop: a call of it counts as an inner loop
    s = 0
    for k in range(k0, k1):
        s += k
    return s


def _via(k):  # calls the looping function: counts too
    return _walk(0, k)


def _loop(src: str) -> ast.For:
    return ast.parse(textwrap.dedent(src)).body[0]


@pytest.mark.parametrize("src, heavy", [
    ("for i in range(n):\n    a[i] = 2.0 * b[i]\n", False),
    ("for i in range(n):\n    for d in ti.static(range(3)):\n        a[i][d] = 0.0\n", False),  # unrolled
    ("for i in range(n):\n    for k in range(k0[i], k1[i]):\n        a[i] += b[k]\n", True),
    ("for i in range(n):\n    while a[i] > 0:\n        a[i] -= 1\n", True),
    ("for i in range(n):\n    a[i] = _walk(0, i)\n", True),
    ("for i in range(n):\n    a[i] = self._via(i)\n", True),   # through a call of a call, by name
    ("for i in range(n):\n    a[i] = ti.sqrt(b[i]).norm()\n", False),
])
def test_a_loop_is_heavy_when_it_runs_an_inner_loop(src, heavy):
    assert runtime._is_heavy(_loop(src), __file__) is heavy


def test_light_mode_serializes_everything_in_a_small_system_only():
    heavy = _loop("for i in range(n):\n    for k in range(k0[i], k1[i]):\n        a[i] += b[k]\n")
    light = _loop("for i in range(n):\n    a[i] = 2.0 * b[i]\n")
    try:
        runtime.init("cpu", "f64", threads=2)
        assert [runtime._serial(loop, __file__) for loop in (heavy, light)] == [False, True]  # size unknown
        runtime.compile_for(runtime.SERIAL_BELOW - 1)
        assert [runtime._serial(loop, __file__) for loop in (heavy, light)] == [True, True]
        runtime.compile_for(runtime.SERIAL_BELOW)
        assert [runtime._serial(loop, __file__) for loop in (heavy, light)] == [False, True]
        runtime.init("cpu", "f64", threads=2, serial_loops="none")
        runtime.compile_for(10)
        assert [runtime._serial(loop, __file__) for loop in (heavy, light)] == [False, False]
    finally:
        runtime.init("cpu", "f64")
