"""`sph export` read back by independent readers: meshio for the particles (.vtu), VTK's own
reader for the walls (.vtp, which meshio does not read), the XML parser for the .pvd
collections, the csv module for the CSV; each compared bit for bit with the log's frames as
sphlog decodes them (itself checked against an independent decode in test_engine_logs)."""

from __future__ import annotations

import csv
import subprocess
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import List, Sequence

import numpy as np
import pytest

import sphlog


def export(sph: Path, log: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(sph), "export", str(log), "--out", str(out), *extra],
        capture_output=True, text=True, timeout=300,
    )


def same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal bit for bit, NaN where the other has NaN (a particle without the field)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


def collection(path: Path) -> List[ET.Element]:
    root = ET.parse(path).getroot()
    assert root.get("type") == "Collection"
    return root.findall("./Collection/DataSet")


@pytest.fixture(params=["heat", "dam"])
def exported_vtk(request: pytest.FixtureRequest, sph: Path, tmp_path_factory: pytest.TempPathFactory):
    log = request.getfixturevalue(f"{request.param}_log")
    out = tmp_path_factory.mktemp(f"vtk-{request.param}")
    proc = export(sph, log, out, "--format", "vtk")
    assert proc.returncode == 0, proc.stderr
    return log, out


def test_vtu_files_equal_the_frames(exported_vtk) -> None:
    meshio = pytest.importorskip("meshio")
    log_path, out = exported_vtk
    log = sphlog.open(log_path)
    files = sorted(out.glob("particles_*.vtu"))
    assert len(files) == len(log) >= 2
    for frame, path in zip(log.frames(), files):
        mesh = meshio.read(path)
        n = len(frame)
        assert mesh.points.shape == (n, 3)
        assert same(mesh.points[:, :2], frame.fields["position"]) and (mesh.points[:, 2] == 0).all()
        assert [c.type for c in mesh.cells] == ["vertex"] and len(mesh.cells[0].data) == n
        data = mesh.point_data
        assert (data["kind"] == frame.kinds).all() and (data["id"] == frame.ids).all()
        floats = {name for name, a in frame.fields.items() if name != "id"}
        assert floats <= set(data), f"{path.name} lacks {floats - set(data)}"
        for name in floats:
            assert data[name].dtype == np.float64
            assert same(data[name].reshape(n, -1), frame.fields[name]), f"{path.name}: {name}"


def test_pvd_lists_every_frame_with_its_time(exported_vtk) -> None:
    log_path, out = exported_vtk
    log = sphlog.open(log_path)
    sets = collection(out / "particles.pvd")
    assert [s.get("file") for s in sets] == [p.name for p in sorted(out.glob("particles_*.vtu"))]
    # Times written in full precision: they read back as the logged times exactly.
    assert [float(s.get("timestep")) for s in sets] == log.frame_times().tolist()
    walls = collection(out / "walls.pvd")
    assert [float(s.get("timestep")) for s in walls] == log.frame_times().tolist()


def test_vtp_walls_equal_the_logged_walls(exported_vtk) -> None:
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    log_path, out = exported_vtk
    log = sphlog.open(log_path)
    for time, path in zip(log.frame_times(), sorted(out.glob("walls_*.vtp"))):
        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(str(path))
        reader.Update()
        poly = reader.GetOutput()
        walls = log.walls(time)
        assert poly.GetNumberOfLines() == len(walls)
        points = vtk_to_numpy(poly.GetPoints().GetData())
        expect = np.vstack([w["points"] for w in walls])
        assert same(points[:, :2], expect) and (points[:, 2] == 0).all()
        # A closed wall's line comes back to its first vertex.
        lines = vtk_to_numpy(poly.GetLines().GetConnectivityArray())
        closed = sum(w["closed"] for w in walls)
        assert len(lines) == len(expect) + closed


def test_csv_equals_the_frames(sph: Path, heat_log: Path, tmp_path: Path) -> None:
    proc = export(sph, heat_log, tmp_path, "--format", "csv")
    assert proc.returncode == 0, proc.stderr
    log = sphlog.open(heat_log)
    files = sorted(tmp_path.glob("particles_*.csv"))
    assert len(files) == len(log)
    for frame, path in zip(log.frames(), files):
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        head, body = rows[0], rows[1:]
        assert head[:2] == ["id", "kind"] and len(body) == len(frame)
        assert [int(r[0]) for r in body] == frame.ids.tolist()
        assert [r[1] for r in body] == [sphlog.KIND_NAMES[k] for k in frame.kinds]
        for name, labels in frame.labels.items():
            if not labels or name == "id":
                continue
            cols = [head.index(label) for label in labels]
            values = np.array(
                [[float(r[c]) if r[c] else np.nan for c in cols] for r in body], dtype=np.float64
            )
            assert same(values, frame.fields[name]), f"{path.name}: {name}"


def test_every_and_fields(sph: Path, dam_log: Path, tmp_path: Path) -> None:
    meshio = pytest.importorskip("meshio")
    log = sphlog.open(dam_log)
    proc = export(sph, dam_log, tmp_path, "--format", "vtk", "--every", "2", "--fields", "pressure")
    assert proc.returncode == 0, proc.stderr
    n = len(log)
    kept = [k for k in range(n) if k % 2 == 0 or k == n - 1]
    files = sorted(tmp_path.glob("particles_*.vtu"))
    assert [int(p.stem.split("_")[1]) for p in files] == kept
    data = meshio.read(files[-1]).point_data
    assert set(data) == {"kind", "id", "position", "pressure"}
    assert same(data["pressure"].reshape(-1, 1), log.frame(-1).fields["pressure"])


def test_a_part_log_exports_its_complete_frames(sph: Path, heat_log: Path, tmp_path: Path) -> None:
    data = heat_log.read_bytes()
    part = tmp_path / "run.mcap.part"
    part.write_bytes(data[: int(len(data) * 0.7)])
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        complete = len(sphlog.open(part))
    assert 1 <= complete < len(sphlog.open(heat_log))
    out = tmp_path / "vtk"
    proc = export(sph, part, out, "--format", "vtk")
    assert proc.returncode == 0, proc.stderr
    assert "ends early" in proc.stderr and f"{complete} complete frames" in proc.stderr
    assert len(list(out.glob("particles_*.vtu"))) == complete


@pytest.mark.parametrize(
    "args, says",
    [
        (["--format", "vtk", "--fields", "no_such_field"], "no_such_field"),
        (["--format", "vtk", "--every", "0"], "--every"),
        (["--format", "stl"], "stl"),
    ],
)
def test_bad_input_writes_nothing(
    sph: Path, heat_log: Path, tmp_path: Path, args: Sequence[str], says: str
) -> None:
    out = tmp_path / "out"
    proc = export(sph, heat_log, out, *args)
    assert proc.returncode != 0 and says in proc.stderr, proc.stderr
    assert not out.exists() or not any(out.iterdir()), list(out.iterdir())
