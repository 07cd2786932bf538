"""sphlog on logs written here with the official MCAP writer: the walls channel, groups with
different fields, the kind order, frames the reader must refuse, pandas. No engine binary
needed."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import sphlog
from conftest import frame_message, write_log

FIELDS = {
    "position": ["position.x", "position.y"],
    "pressure": ["pressure"],
    "id": ["id"],
    "fluid": [],
    "thermal": ["thermal.diffusivity"],
    "dynamic_boundary": [],
}


def groups(t: float) -> list:
    return [
        {   # fluid and thermal: fluid comes first in the kind order
            "components": ["fluid", "thermal", "position", "pressure", "id"],
            "count": 3,
            "columns": {
                "position": [[0.0, t], [1.0, t], [2.0, t]],
                "pressure": [[1.0], [2.0], [3.0]],
                "id": [[10.0], [11.0], [12.0]],
                "thermal": [[0.5], [0.5], [0.5]],
            },
        },
        {   # no pressure and no id here
            "components": ["dynamic_boundary", "thermal", "position"],
            "count": 2,
            "columns": {"position": [[5.0, 0.0], [6.0, 0.0]], "thermal": [[0.1], [0.2]]},
        },
        {   # no marker at all
            "components": ["position"],
            "count": 1,
            "columns": {"position": [[9.0, 9.0]]},
        },
    ]


def wall_message(step: int, t: float, x: float) -> dict:
    return {
        "step": step,
        "time": t,
        "walls": [
            {"name": "tank", "points": [[0.0, 1.0], [0.0, 0.0], [4.0, 0.0], [4.0, 1.0]], "closed": False},
            {"name": "piston", "points": [[x, 0.0], [x, 0.5]], "closed": False},
        ],
    }


@pytest.fixture
def synthetic(tmp_path: Path) -> Path:
    frames = [
        frame_message(0, 0.0, 0.1, groups(0.0), FIELDS),
        frame_message(10, 1.0, 0.1, groups(1.0), FIELDS, compact=False),  # the slow path
        frame_message(20, 2.0, 0.1, groups(2.0), FIELDS),
    ]
    stats = [
        {"step": 0, "time": 0.0, "dt": 0.1, "a": 1.0},
        {"step": 10, "time": 1.0, "dt": 0.1, "b": 2.0},
        {"step": 20, "time": 2.0, "dt": 0.1, "a": 3.0, "b": 4.0},
    ]
    walls = [wall_message(0, 0.0, 0.0), wall_message(10, 1.0, 0.25), wall_message(20, 2.0, 0.5)]
    scene = {"name": "piston", "format": "2", "ron": "(case: fluid(dx: 0.1), dt: 0.1, t_end: 2.0)"}
    return write_log(tmp_path / "run.mcap", frames, stats, walls, {"wall_s": 1.0, "steps": 20, "end": "t_end", "results": {}}, scene)


def test_fields_kinds_ids(synthetic: Path) -> None:
    log = sphlog.open(synthetic)
    assert len(log) == 3 and log.complete
    f = log.frame(1)
    assert (f.step, f.time, f.dt) == (10, 1.0, 0.1)
    assert f.kinds.tolist() == [1, 1, 1, 4, 4, 0]
    assert f.ids.tolist() == [10, 11, 12, -1, -1, -1]
    assert set(f.fields) == {"position", "pressure", "id", "thermal"}  # markers have no field
    assert f.fields["position"].shape == (6, 2)
    assert f.fields["position"][:, 1].tolist() == [1.0] * 3 + [0.0] * 2 + [9.0]
    p = f.fields["pressure"][:, 0]
    assert p[:3].tolist() == [1.0, 2.0, 3.0] and np.isnan(p[3:]).all()
    d = f.fields["thermal"][:, 0]
    assert d[:5].tolist() == [0.5, 0.5, 0.5, 0.1, 0.2] and np.isnan(d[5])
    assert [g.kind for g in f.groups] == [1, 4, 0] and [g.start for g in f.groups] == [0, 3, 5]
    assert f.kind_mask("dynamic_boundary").tolist() == [False] * 3 + [True] * 2 + [False]
    assert [fr.step for fr in log.frames()] == [0, 10, 20]
    assert log.frame_times().tolist() == [0.0, 1.0, 2.0]


def test_stats_fill_nan(synthetic: Path) -> None:
    s = sphlog.open(synthetic).stats()
    assert list(s) == ["step", "time", "dt", "a", "b"]
    assert s["step"].tolist() == [0, 10, 20]
    assert s["a"][0] == 1.0 and np.isnan(s["a"][1]) and s["a"][2] == 3.0
    assert np.isnan(s["b"][0]) and s["b"][1:].tolist() == [2.0, 4.0]


def test_walls_by_time(synthetic: Path) -> None:
    log = sphlog.open(synthetic)
    assert log.wall_times().tolist() == [0.0, 1.0, 2.0]
    first = log.walls()
    assert [w["name"] for w in first] == ["tank", "piston"]
    assert first[0]["points"].shape == (4, 2) and first[0]["points"].dtype == np.float64
    assert first[0]["closed"] is False
    assert first[1]["points"][:, 0].tolist() == [0.0, 0.0]
    piston = lambda t: log.walls(time=t)[1]["points"][0, 0]  # noqa: E731
    assert piston(0.0) == 0.0 and piston(0.99) == 0.0 and piston(1.0) == 0.25
    assert piston(1.5) == 0.25 and piston(2.0) == 0.5 and piston(100.0) == 0.5
    assert piston(-1.0) == 0.0  # before the first message: the first
    # The arrays handed out are copies.
    first[1]["points"][:] = 99.0
    assert log.walls()[1]["points"][0, 0] == 0.0


def test_scene_case_format_run(synthetic: Path) -> None:
    log = sphlog.open(synthetic)
    assert log.scene == {"case": {"name": "fluid", "dx": 0.1}, "dt": 0.1, "t_end": 2.0}
    assert log.case == "piston" and log.format == 2
    assert log.run_record() == {"wall_s": 1.0, "steps": 20, "end": "t_end", "results": {}}


def test_case_falls_back_to_the_ron(tmp_path: Path) -> None:
    log = sphlog.open(write_log(tmp_path / "a.mcap", scene={"ron": "(case: dam_break(dx: 0.1))"}))
    assert log.case == "dam_break" and log.format == 1 and len(log) == 0
    assert log.walls() == [] and log.run_record() is None


def test_bad_column_is_a_clear_error(tmp_path: Path) -> None:
    g = groups(0.0)
    g[0]["columns"]["pressure"] = [[1.0], [2.0]]  # 2 values for 3 particles
    log = sphlog.open(write_log(tmp_path / "bad.mcap", [frame_message(0, 0.0, 0.1, g, FIELDS)]))
    with pytest.raises(sphlog.LogError, match=r"frame 0 .*column `pressure` holds 16 bytes for 3 particles"):
        log.frame(0)


def test_missing_column_is_a_clear_error(tmp_path: Path) -> None:
    g = groups(0.0)
    del g[1]["columns"]["thermal"]
    log = sphlog.open(write_log(tmp_path / "bad.mcap", [frame_message(0, 0.0, 0.1, g, FIELDS)]))
    with pytest.raises(sphlog.LogError, match="lacks the column `thermal`"):
        log.frame(0)


def test_undecodable_frame_head_stops_the_read(tmp_path: Path) -> None:
    good = frame_message(0, 0.0, 0.1, groups(0.0), FIELDS)
    path = write_log(tmp_path / "bad.mcap", [good, b"{not json"])
    with pytest.warns(sphlog.TruncatedLogWarning, match="does not decode"):
        log = sphlog.open(path)
    assert len(log) == 1 and log.frame(0).step == 0


def test_pandas_missing_is_a_clear_import_error(synthetic: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pandas", None)  # `import pandas` raises ImportError
    log = sphlog.open(synthetic)
    with pytest.raises(ImportError, match=r"needs pandas.*pip install pandas"):
        log.stats(pandas=True)
    assert isinstance(log.stats(), dict)


def test_pandas_dataframe(synthetic: Path) -> None:
    pd = pytest.importorskip("pandas")
    df = sphlog.open(synthetic).stats(pandas=True)
    assert isinstance(df, pd.DataFrame) and list(df.columns) == ["step", "time", "dt", "a", "b"]
    assert df["step"].tolist() == [0, 10, 20]


def test_context_manager_and_reopen(synthetic: Path) -> None:
    with sphlog.open(synthetic) as log:
        assert log.frame(0).step == 0
    assert log.frame(2).step == 20  # the file opens again when needed
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert "frames=3" in repr(sphlog.open(synthetic))
