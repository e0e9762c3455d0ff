"""taichi_isph.io: VTU/PVD output and checkpoints, written atomically."""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

from taichi_isph import io as tio


def _frame_data(n: int, dim: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    points = rng.random((n, dim))
    data = {
        "p": rng.standard_normal(n),
        "v": rng.standard_normal((n, dim)),
        "kind": rng.integers(0, 3, n).astype(np.int32),
        "surface": rng.random(n) < 0.5,
    }
    return points, data


@pytest.mark.parametrize("dim", [2, 3])
def test_vtu_round_trip(tmp_path, dim):
    points, data = _frame_data(57, dim)
    path = tmp_path / "sub" / "frame.vtu"  # parent folder is created
    tio.write_vtu(path, points, data)
    mesh = meshio.read(path)
    assert mesh.points.shape == (57, 3)
    np.testing.assert_array_equal(mesh.points[:, :dim], points)
    if dim == 2:
        np.testing.assert_array_equal(mesh.points[:, 2], 0.0)
    assert mesh.cells[0].type == "vertex"
    np.testing.assert_array_equal(mesh.cells[0].data.ravel(), np.arange(57))
    np.testing.assert_array_equal(mesh.point_data["p"], data["p"])
    assert mesh.point_data["v"].shape == (57, 3)  # 2D vectors padded to 3 components
    np.testing.assert_array_equal(mesh.point_data["v"][:, :dim], data["v"])
    np.testing.assert_array_equal(mesh.point_data["v"][:, dim:], 0.0)
    np.testing.assert_array_equal(mesh.point_data["kind"], data["kind"])
    np.testing.assert_array_equal(mesh.point_data["surface"], data["surface"].astype(np.uint8))
    assert [p.name for p in path.parent.iterdir()] == ["frame.vtu"]  # no temp file left behind


def test_vtu_rejects_bad_shapes(tmp_path):
    with pytest.raises(ValueError, match="points"):
        tio.write_vtu(tmp_path / "a.vtu", np.zeros((4, 4)), {})
    with pytest.raises(ValueError, match="point_data"):
        tio.write_vtu(tmp_path / "a.vtu", np.zeros((4, 2)), {"p": np.zeros(3)})


def _pvd_entries(path):
    root = ET.parse(path).getroot()
    assert root.attrib["type"] == "Collection"
    return [(float(d.attrib["timestep"]), d.attrib["file"]) for d in root.iter("DataSet")]


def test_pvd_lists_frames_and_continues_after_reopening(tmp_path):
    times = [0.0, 1.0e-6, 2.5e-6, 0.1 + 0.2]  # 0.1 + 0.2 checks repr-exact timesteps
    series = tio.PvdSeries(tmp_path / "out", "drop")
    for k, t in enumerate(times[:2]):
        points, data = _frame_data(10, 2, seed=k)
        series.add(t, points, data)
    assert _pvd_entries(series.pvd_path) == [(0.0, "drop_00000.vtu"), (1.0e-6, "drop_00001.vtu")]

    reopened = tio.PvdSeries(tmp_path / "out", "drop")  # a restarted run
    assert reopened.frames == series.frames
    for k, t in enumerate(times[2:], start=2):
        points, data = _frame_data(10, 2, seed=k)
        reopened.add(t, points, data)
    entries = _pvd_entries(reopened.pvd_path)
    assert entries == [(t, f"drop_{k:05d}.vtu") for k, t in enumerate(times)]
    assert [fr.time for fr in reopened.frames] == times
    for k, (_, file) in enumerate(entries):
        mesh = meshio.read(tmp_path / "out" / file)
        np.testing.assert_array_equal(mesh.points[:, :2], _frame_data(10, 2, seed=k)[0])

    with pytest.raises(ValueError, match="truncate"):
        reopened.add(1.0e-6, *_frame_data(10, 2))
    reopened.truncate(1.0e-6)  # restart from a checkpoint at t = 1 µs
    reopened.add(2.0e-6, *_frame_data(10, 2))
    assert _pvd_entries(reopened.pvd_path) == [
        (0.0, "drop_00000.vtu"), (1.0e-6, "drop_00001.vtu"), (2.0e-6, "drop_00002.vtu"),
    ]


def test_checkpoint_round_trip_is_bit_exact(tmp_path):
    rng = np.random.default_rng(1)
    arrays = {
        "x": rng.standard_normal((100, 3)),
        "v": rng.standard_normal((100, 3)) * 1e-300,  # subnormal-scale values survive too
        "kind": rng.integers(-5, 5, 100).astype(np.int64),
        "body": rng.integers(0, 3, 100).astype(np.int32),
        "special": np.array([np.nan, np.inf, -np.inf, -0.0, 5e-324]),
        "empty": np.zeros((0, 2)),
    }
    meta = {
        "t": 0.1 + 0.2, "dt": 1.0 / 3.0, "step": 12345, "tiny": 5e-324, "big": 1.7976931348623157e308,
        "name": "drop ü", "flags": [True, False, None], "nested": {"sigma": 0.072, "dims": [2, 3]},
        "np_float": np.float64(2.0) / 3.0, "np_int": np.int64(7),
    }
    path = tmp_path / "ckpt" / "state.npz"
    tio.save_checkpoint(path, arrays, meta)
    loaded, meta2 = tio.load_checkpoint(path)
    assert set(loaded) == set(arrays)
    for k, a in arrays.items():
        assert loaded[k].dtype == a.dtype and loaded[k].shape == a.shape
        assert loaded[k].tobytes() == a.tobytes(), k  # bit-exact, including NaN payloads and -0.0
    expected = dict(meta, np_float=2.0 / 3.0, np_int=7)
    assert meta2 == expected
    assert meta2["t"].hex() == (0.1 + 0.2).hex() and meta2["dt"].hex() == (1.0 / 3.0).hex()
    # the meta entry is a plain unicode string: readable with pickle disabled
    with np.load(path, allow_pickle=False) as f:
        assert json.loads(str(f["meta_json"][()]))["step"] == 12345


def test_checkpoint_rejects_reserved_and_object_arrays(tmp_path):
    with pytest.raises(ValueError, match="reserved"):
        tio.save_checkpoint(tmp_path / "c.npz", {"meta_json": np.zeros(2)}, {})
    with pytest.raises(ValueError, match="object"):
        tio.save_checkpoint(tmp_path / "c.npz", {"a": np.array([1, "x", None], dtype=object)}, {})


def _crash_on_replace(monkeypatch):
    def boom(src, dst):
        raise OSError("simulated crash during os.replace")

    monkeypatch.setattr(os, "replace", boom)


def _listing(folder):
    return sorted(p.name for p in folder.iterdir())


def test_crash_mid_write_keeps_previous_checkpoint(tmp_path, monkeypatch):
    path = tmp_path / "state.npz"
    tio.save_checkpoint(path, {"x": np.arange(5.0)}, {"step": 1})
    before = path.read_bytes()
    _crash_on_replace(monkeypatch)
    with pytest.raises(OSError, match="simulated crash"):
        tio.save_checkpoint(path, {"x": np.arange(7.0)}, {"step": 2})
    monkeypatch.undo()
    assert path.read_bytes() == before
    arrays, meta = tio.load_checkpoint(path)
    np.testing.assert_array_equal(arrays["x"], np.arange(5.0))
    assert meta == {"step": 1}
    assert _listing(tmp_path) == ["state.npz"]  # the temp file was cleaned up


def test_crash_mid_write_keeps_previous_text_json_vtu_and_pvd(tmp_path, monkeypatch):
    tio.atomic_write_text(tmp_path / "a.txt", "old")
    tio.atomic_write_json(tmp_path / "b.json", {"v": 1})
    series = tio.PvdSeries(tmp_path, "s")
    series.add(0.0, *_frame_data(8, 3, seed=0))
    vtu_before = (tmp_path / "s_00000.vtu").read_bytes()
    pvd_before = series.pvd_path.read_bytes()
    files_before = _listing(tmp_path)

    _crash_on_replace(monkeypatch)
    with pytest.raises(OSError):
        tio.atomic_write_text(tmp_path / "a.txt", "new")
    with pytest.raises(OSError):
        tio.atomic_write_json(tmp_path / "b.json", {"v": 2})
    with pytest.raises(OSError):
        tio.write_vtu(tmp_path / "s_00000.vtu", *_frame_data(9, 3, seed=1))
    with pytest.raises(OSError):
        series.add(1.0, *_frame_data(8, 3, seed=2))
    monkeypatch.undo()

    assert (tmp_path / "a.txt").read_text() == "old"
    assert json.loads((tmp_path / "b.json").read_text()) == {"v": 1}
    assert (tmp_path / "s_00000.vtu").read_bytes() == vtu_before
    assert series.pvd_path.read_bytes() == pvd_before
    assert _listing(tmp_path) == files_before
    assert len(tio.PvdSeries(tmp_path, "s").frames) == 1
