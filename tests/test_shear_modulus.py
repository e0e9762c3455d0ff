"""tools/shear_modulus.py: affine lattice shear modulus per pairwise profile (physics.md §10, issue
"pairwise-force profiles compared")."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import load_tool
from scipy.integrate import quad

sm = load_tool("shear_modulus")

PARTS = ("pair", "pressure", "total")


@pytest.mark.parametrize(
    "profile, dim, rc, h",
    [
        ("cosine", 2, 4, 1.3),   # the paper's profile; lattice points on the cutoff shell (kink)
        ("cosine", 2, 5, 1.5),   # shell points with X·Y ≠ 0 under the xy shear; total ≈ 0
        ("cosine", 2, 4.5, 1.3),  # no shell points
        ("smooth", 2, 6, 2.0),
        ("cosine", 3, 4, 1.3),
        ("smooth", 3, 6, 2.0),
    ],
)
def test_finite_difference_matches_born_sum(profile, dim, rc, h):
    r = sm.shear_modulus(profile, dim, rc, h)
    for o, v in r["orientations"].items():
        for part in PARTS:
            an, fd = v[f"G_{part}_over_P0"], v[f"fd_G_{part}_over_P0"]
            # relative 1e-4; floor 1e-3 P0 for sums that cancel to ≈ 0 (FD noise is ≈ 1e-9 P0)
            assert abs(fd - an) <= 1e-4 * max(abs(an), 1e-3), (o, part, an, fd)
    assert r["fd_rel_err"] < 1e-4


def test_cosine_r4_h13_against_physics_md(capsys):
    """physics.md §10 quotes G_pair ≈ 0.27 P0 and G_pressure ≈ 0.11 P0 (0.02 P0 at h = 1.5 dx).

    Those are the 45° shear (pure shear along the lattice axes): reproduced here within a few per cent.
    The softer xy shear, which the tool reports as G_total, is 3× smaller (0.117 P0, pressure part
    +0.004 P0); that value is this computation's own, checked by the finite difference above.
    """
    r = sm.shear_modulus("cosine", 2, 4, 1.3)
    r15 = sm.shear_modulus("cosine", 2, 4, 1.5)
    r8 = sm.shear_modulus("cosine", 2, 8, 1.5)
    g45, g45_15, g45_8 = r["orientations"]["45"], r15["orientations"]["45"], r8["orientations"]["45"]
    with capsys.disabled():
        print(f"\ncosine (4, 1.3) dx 45°: G_pair {g45['G_pair_over_P0']:.4f} (physics.md 0.27), "
              f"G_pressure {g45['G_pressure_over_P0']:.4f} (0.11), h = 1.5: "
              f"{g45_15['G_pressure_over_P0']:.4f} (0.02); (8, 1.5) total "
              f"{g45_8['G_total_over_P0']:.4f} (0.15)")
        print(f"cosine (4, 1.3) dx xy:  G_pair {r['G_pair_over_P0']:.4f}, G_pressure "
              f"{r['G_pressure_over_P0']:.4f}, G_total {r['G_total_over_P0']:.4f} P0 = "
              f"{r['G_total_over_capillary']:.2f} σ/R (45°: {r['G_45_over_capillary']:.2f} σ/R)")
    assert 0.5 * 0.27 < g45["G_pair_over_P0"] < 2.0 * 0.27
    assert 0.5 * 0.11 < g45["G_pressure_over_P0"] < 2.0 * 0.11
    assert 0.5 * 0.02 < g45_15["G_pressure_over_P0"] < 2.0 * 0.02
    assert 0.5 * 0.15 < g45_8["G_total_over_P0"] < 2.0 * 0.15
    assert 0.5 * 12 < r["G_45_over_capillary"] < 2.0 * 12  # "predicted 12×" σ/R at R = 20 dx
    # the reported (softer) modulus: xy, this computation's values
    assert r["orientation"] == "xy" and r["stable"]
    assert r["G_pair_over_P0"] == pytest.approx(0.1137, abs=5e-4)
    assert r["G_pressure_over_P0"] == pytest.approx(0.0036, abs=5e-4)
    assert r["G_total_over_P0"] == pytest.approx(0.1172, abs=5e-4)
    assert r["G_total_over_P0"] < g45["G_total_over_P0"] / 2.5
    # the pressure part depends on h only (in units of P0), not on the profile or r_c
    assert sm.shear_modulus("smooth", 2, 6, 1.3)["orientations"]["45"]["G_pressure_over_P0"] == pytest.approx(
        g45["G_pressure_over_P0"], rel=1e-12
    )


def test_smooth_well_is_softer_than_cosine():
    cos = sm.shear_modulus("cosine", 2, 4, 1.3)
    smooth = sm.shear_modulus("smooth", 2, 6, 2.0)
    assert abs(smooth["G_total_over_P0"]) < abs(cos["G_total_over_P0"]) / 10
    assert abs(smooth["G_total_over_capillary"]) < abs(cos["G_total_over_capillary"]) / 10
    for o in ("xy", "45"):
        g_smooth, g_cos = smooth["orientations"][o], cos["orientations"][o]
        assert abs(g_smooth["G_total_over_P0"]) < abs(g_cos["G_total_over_P0"])


@pytest.mark.parametrize("profile, dim, rc, h", [("cosine", 2, 4, 1.3), ("smooth", 3, 6, 2.0)])
def test_scale_free_in_dx_and_s(profile, dim, rc, h):
    a = sm.shear_modulus(profile, dim, rc, h)
    b = sm.shear_modulus(profile, dim, rc, h, dx=1.0e-5, s=3.0e-9)
    for key in ("G_pair_over_P0", "G_pressure_over_P0", "G_total_over_P0", "G_total_over_capillary",
                "K_total_over_P0", "residual_stress_over_P0", "P0_over_sigma_rc"):
        assert b[key] == pytest.approx(a[key], rel=1e-9, abs=1e-12), key
    assert a["orientation"] == b["orientation"] and a["cutoff_shell_pairs"] == b["cutoff_shell_pairs"]


@pytest.mark.parametrize(
    "profile, dim, rc, h", [("cosine", 2, 4, 1.3), ("smooth", 2, 6, 2.0), ("cosine", 3, 4, 1.5)]
)
def test_xy_and_45_are_the_extremes(profile, dim, rc, h):
    """Square / cubic symmetry: G(θ) = G_xy + (G_45 − G_xy) sin²2θ, so min(G_xy, G_45) is the softest."""
    angles = np.linspace(0.0, 90.0, 13)
    g = sm.shear_modulus_vs_angle(profile, dim, rc, h, angles)
    r = sm.shear_modulus(profile, dim, rc, h)
    g_xy, g_45 = r["orientations"]["xy"]["G_total_over_P0"], r["orientations"]["45"]["G_total_over_P0"]
    np.testing.assert_allclose(g, g_xy + (g_45 - g_xy) * np.sin(np.radians(2 * angles)) ** 2, atol=1e-12)
    assert r["G_total_over_P0"] == pytest.approx(min(g_xy, g_45)) == pytest.approx(g.min())


def test_smooth_well_at_rc_2h_cancels_the_pressure_force():
    """f = −q(1−q)³ at r_c = 2h has the shape of −dW/dr, and P0 = −P_v makes the two pair forces cancel."""
    r = sm.shear_modulus("smooth", 2, 4, 2.0)
    for o in ("xy", "45"):
        assert abs(r["orientations"][o]["G_total_over_P0"]) < 1e-12
    assert abs(r["K_total_over_P0"]) < 1e-12 and abs(r["residual_stress_over_P0"]) < 1e-12


def test_lattice_pressures_balance():
    """φ_p = 2 P0 V² W carries ≈ P0 of stress on the lattice, P_v(lattice) ≈ P_v(mean field), so the
    pre-stressed lattice is near zero total stress (what a free drop needs)."""
    for profile, rc, h in [("cosine", 4, 1.3), ("smooth", 6, 2.0)]:
        r = sm.shear_modulus(profile, 2, rc, h)
        assert r["P_pressure_lattice_over_P0"] == pytest.approx(1.0, abs=0.05)
        assert r["P_v_lattice_over_P0"] == pytest.approx(-1.0, abs=0.05)
        assert abs(r["residual_stress_over_P0"]) < 0.05
        lat = sm.shear_modulus(profile, 2, rc, h, p0="lattice")
        assert abs(lat["residual_stress_over_P0"]) < 1e-12


@pytest.mark.parametrize("dim", [2, 3])
def test_local_wendland_kernel(dim):
    h = 1.3
    w = lambda r: sm.wendland_c2(r, h, dim)[0]
    area = 2 * math.pi if dim == 2 else 4 * math.pi
    assert quad(lambda r: area * r ** (dim - 1) * w(r), 0, 2 * h)[0] == pytest.approx(1.0, rel=1e-10)
    r = np.linspace(0.05, 2.5, 40) * h
    eps = 1e-6
    _, dw, d2w = sm.wendland_c2(r, h, dim)
    np.testing.assert_allclose(dw, (w(r + eps) - w(r - eps)) / (2 * eps), atol=1e-7)
    np.testing.assert_allclose(d2w, (sm.wendland_c2(r + eps, h, dim)[1] - sm.wendland_c2(r - eps, h, dim)[1])
                               / (2 * eps), atol=1e-6)


def test_cli_json_and_table(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert sm.main(["--profile", "smooth", "--dim", "2", "--rc", "6", "--h", "2.0", "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    assert r["profile"] == "smooth" and r["rc_over_dx"] == 6.0 and "orientations" in r
    assert sm.main(["--table"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert sum(line.startswith(("cosine", "smooth")) for line in lines) >= len(sm.TABLE_2D) + len(sm.TABLE_3D)
    with pytest.raises(ValueError, match="dim"):
        sm.shear_modulus("cosine", 4, 4, 1.3)
    with pytest.raises(ValueError, match="profile"):
        sm.shear_modulus("gauss", 2, 4, 1.3)
