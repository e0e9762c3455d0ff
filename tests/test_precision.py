"""f32 storage (``--precision f32``, Taichi's default_fp) runs the wall-bounded cases: the test session is
f64, so the f32 run is a subprocess. A wall particle whose only liquid neighbours sit at the kernel
support's edge has PPE coefficients that round to 0 in f32 (3e3 against 1e6 in f64); its row used to get a
zero diagonal and every f32 run with a wall stopped at step 1 with a non-finite CG residual."""

import json
import math
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow


def test_f32_runs_the_sessile_drop_smoke_tier(tmp_path):
    cmd = [sys.executable, "-m", "validation", "contact_angle", "--tier", "smoke", "--precision", "f32",
           "--jobs", "1", "--results-dir", str(tmp_path)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    data = json.loads((tmp_path / "contact_angle" / "smoke.json").read_text())
    assert data["precision"] == "f32"
    assert all(v["ok"] for v in data["variants"]), [v["error_message"] for v in data["variants"]]
    assert all(math.isfinite(m["measured"]) for k, m in data["metrics"].items() if k.endswith("/theta_fit"))
