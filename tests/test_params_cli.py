import subprocess
import sys

import numpy as np
import pytest

from taichi_isph.params import SimParams


@pytest.mark.parametrize("key,value,needle", [
    ("dx", -1e-5, "dx > 0"),
    ("mu", -1e-3, "mu >= 0"),
    ("sigma", -0.07, "sigma >= 0"),
    ("theta_deg", 0.0, "0 < theta_deg < 180"),
    ("theta_deg", 181.0, "0 < theta_deg < 180"),
    ("profile", "lennard-jones", "one of"),
    ("rc_over_dx", 0.5, "1.5 <= rc_over_dx"),
    ("wall_pressure", "mirror", "'solved' or 'local'"),
])
def test_bad_values_name_parameter_and_range(key, value, needle):
    with pytest.raises(ValueError) as err:
        SimParams(**{key: value})
    assert key in str(err.value) and needle in str(err.value)


def test_unknown_parameter_lists_valid_ones():
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['viscosityy'\].*allowed: \['dim'"):
        SimParams.from_dict({"viscosityy": 1.0})
    with pytest.raises(ValueError, match="unknown parameter"):
        SimParams().replace(surface_tension=0.07)


def test_overflowed_capacity_is_rejected(ti_cpu):
    from taichi_isph.particles import Particles

    ps = Particles(2, 4)
    with pytest.raises(ValueError, match="exceeds capacity=4"):
        ps.set(np.zeros((5, 2)), np.zeros(5, np.int32))


def test_unstable_time_step_request_is_rejected():
    with pytest.raises(ValueError, match="dt_safety"):
        SimParams(dt_safety=10.0)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "taichi_isph.cli", *args], capture_output=True, text=True,
                          timeout=120)


def test_cli_bad_input_one_line_exit_2():
    r = _cli("--arch", "tpu", "info")
    assert r.returncode == 2 and "tpu" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_cli_info_runs():
    r = _cli("info")
    assert r.returncode == 0 and "taichi-isph" in r.stdout and "precision=f64" in r.stdout
