"""sphlog against logs the engine writes: what `sph inspect --json` says, known frames, the
stats times, the scene, a format-1 log."""

from __future__ import annotations

import base64
import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

import sphlog
from conftest import FORMAT1_LOG, REPO, inspect, run_sph


def kind_counts(frame: sphlog.Frame) -> dict:
    return {sphlog.KIND_NAMES[k]: n for k, n in Counter(frame.kinds.tolist()).items()}


def test_against_inspect(sph: Path, engine_log: Path) -> None:
    engine = inspect(sph, engine_log)
    log = sphlog.open(engine_log)
    assert log.complete and engine["complete"] is True
    assert len(log) == engine["frames"]
    assert len(log.stats()["step"]) == engine["stats"]
    assert log.case == engine["scene"]
    first = log.frame(0)
    assert len(first) == engine["first_frame_particles"]
    assert kind_counts(first) == engine["first_frame_kinds"]
    assert {t: c.messages for t, c in log.channels.items()} == {
        t: c["messages"] for t, c in engine["channels"].items()
    }
    for topic, c in engine["channels"].items():
        assert log.channels[topic].schema == c["schema"]
        assert log.channels[topic].schema_encoding == c["schema_encoding"]
        assert log.channels[topic].message_encoding == c["message_encoding"]


def test_frames_equal_an_independent_decode(engine_log: Path) -> None:
    """Every frame, every column, bit for bit, against the official reader and base64."""
    log = sphlog.open(engine_log)
    with open(engine_log, "rb") as f:
        messages = [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=["/sph/frame"])]
    assert len(messages) == len(log)
    for k, (msg, frame) in enumerate(zip(messages, log.frames())):
        assert frame.index == k
        assert (frame.step, frame.time, frame.dt) == (msg["step"], msg["time"], msg["dt"])
        assert len(frame) == msg["particles"]
        start = 0
        for g in msg["groups"]:
            n = g["count"]
            for name, text in g["columns"].items():
                raw = base64.b64decode(text)
                assert frame.fields[name][start : start + n].astype("<f8").tobytes() == raw, (k, name)
            start += n
        assert {n: a.shape[1] for n, a in frame.fields.items()} == {
            n: len(v) for n, v in msg["fields"].items() if v
        }


def test_frame_access(engine_log: Path) -> None:
    log = sphlog.open(engine_log)
    times = log.frame_times()
    assert times.shape == (len(log),) and np.all(np.diff(times) > 0)
    assert np.all(np.diff(log.frame_steps()) > 0)
    last = log.frame(-1)
    assert last.index == len(log) - 1 and last.time == times[-1]
    assert log.frame(1).step == log.frame_steps()[1]
    assert log.frame_at(times[1]) == 1 and log.frame_at(-1.0) == 0
    # Logged times are sums of steps (0.04000000000000012): asking for the round time finds it.
    assert log.frame_at(float(np.round(times[1], 6))) == 1
    assert log.frame_at(times[-1] + 1.0) == len(log) - 1
    with pytest.raises(IndexError):
        log.frame(len(log))
    # The generator decodes one frame at a time: iterating does not keep them.
    it = log.frames()
    assert next(it).index == 0 and next(it).index == 1


def test_fields_shapes_and_kinds(engine_log: Path) -> None:
    for frame in sphlog.open(engine_log).frames():
        n = len(frame)
        assert frame.fields["position"].shape == (n, 2)
        assert frame.fields["density"].shape == (n, 1)
        assert frame.labels["position"] == ["position.x", "position.y"]
        assert all(a.dtype == np.float64 and a.shape[0] == n for a in frame.fields.values())
        assert frame.kinds.shape == (n,) and frame.ids.shape == (n,)
        assert not np.isnan(frame.fields["position"]).any()
        assert sum(g.count for g in frame.groups) == n


def test_ids_unique_and_kept(engine_log: Path) -> None:
    log = sphlog.open(engine_log)
    first = log.frame(0)
    assert log.format >= 2
    assert (first.ids >= 0).all()
    assert len(np.unique(first.ids)) == len(first)
    for frame in log.frames():
        assert len(np.unique(frame.ids)) == len(frame)
        assert set(frame.ids.tolist()) == set(first.ids.tolist())  # no particle made or lost
        # The id column is the ids.
        assert np.array_equal(frame.fields["id"][:, 0], frame.ids.astype(np.float64))


def test_heat_plate_first_frame_is_the_lattice(heat_log: Path) -> None:
    log = sphlog.open(heat_log)
    frame = log.frame(0)
    assert frame.step == 0 and frame.time == 0.0
    plate = frame.kind_mask("thermal")
    assert plate.sum() == 64
    dx = 1.0 / 8
    got = frame.fields["position"][plate]
    i, j = np.meshgrid(np.arange(8), np.arange(8), indexing="ij")
    want = np.column_stack([(i.ravel() + 0.5) * dx, (j.ravel() + 0.5) * dx])
    order = np.lexsort((got[:, 1], got[:, 0]))
    np.testing.assert_allclose(got[order], want, rtol=0, atol=1e-12)
    # The walls' particles (virtual type I) lie on the plate's edges, none inside it.
    walls = frame.fields["position"][frame.kind_mask("virtual_type_i")]
    assert len(walls) == 64
    assert not ((walls > 0) & (walls < 1)).all(axis=1).any()
    # Temperature: every particle has one; the plate starts at t_initial = 0.
    t = frame.fields["temperature"][:, 0]
    assert not np.isnan(t).any() and (t[plate] == 0.0).all()
    # temperature_rate only on the plate: NaN on the walls' particles.
    rate = frame.fields["temperature_rate"][:, 0]
    assert not np.isnan(rate[plate]).any() and np.isnan(rate[~plate]).all()


def test_heat_plate_scene(heat_log: Path) -> None:
    log = sphlog.open(heat_log)
    s = log.scene
    assert (s["dt"], s["t_end"], s["frame_every"], s["stats_every"]) == (1e-5, 5.0, 2000, 100)
    case = s["case"]
    assert case["name"] == "heat_plate" and case["n_p"] == 8  # the override applied
    assert case["kernel"] == "cubic" and case["t_bottom"] == 100.0
    assert case["boundary"]["name"] == "virtual_type_i"
    assert log.case == "heat-plate" and log.format == 2
    assert "heat_plate(" in log.scene_ron
    assert log.engine and log.engine.startswith("sph-engine")


def test_dam_break_scene(dam_log: Path) -> None:
    s = sphlog.open(dam_log).scene
    assert (s["dt"], s["t_end"]) == (1e-4, 0.05)
    assert s["case"]["name"] == "dam_break" and s["case"]["dx"] == 0.1
    assert s["case"]["fluid"]["gravity"] == [0.0, -9.81]
    assert s["case"]["fluid"]["rho0"] == 1000.0


def test_stats_times(engine_log: Path) -> None:
    """Stats every stats_every steps from step 0, and once more at the last step."""
    log = sphlog.open(engine_log)
    stats = log.stats()
    every, dt = log.scene["stats_every"], log.scene["dt"]
    step, time = stats["step"], stats["time"]
    assert step.dtype == np.int64 and time.dtype == np.float64
    assert len({len(v) for v in stats.values()}) == 1
    assert step[0] == 0 and time[0] == 0.0
    assert (step[:-1] % every == 0).all() and np.all(np.diff(step) > 0)
    assert step[-1] == log.frame_steps()[-1] and time[-1] == log.frame_times()[-1]
    assert (stats["dt"] == dt).all()  # both cases keep dt fixed at these sizes
    # With a fixed dt, the times are multiples of dt * stats_every (the last: of dt).
    q = time[:-1] / (dt * every)
    np.testing.assert_allclose(q, np.round(q), rtol=0, atol=1e-6)
    np.testing.assert_allclose(time, step * dt, rtol=1e-9, atol=1e-15)


def test_stats_keys(heat_log: Path, dam_log: Path) -> None:
    heat = sphlog.open(heat_log).stats()
    assert list(heat)[:3] == ["step", "time", "dt"]
    assert {"max_dTdt", "err_max", "err_rms"} <= set(heat)
    # max |dT/dT| is not known at step 0: the engine leaves it out, sphlog gives NaN.
    assert np.isnan(heat["max_dTdt"][0]) and not np.isnan(heat["max_dTdt"][1:]).any()
    dam = sphlog.open(dam_log).stats()
    assert {"kinetic_energy", "front", "mass"} <= set(dam)


def test_stats_pandas(heat_log: Path) -> None:
    pd = pytest.importorskip("pandas")
    df = sphlog.open(heat_log).stats(pandas=True)
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns)[:3] == ["step", "time", "dt"]
    assert len(df) == len(sphlog.open(heat_log).stats()["step"])


def test_run_record(engine_log: Path) -> None:
    run = sphlog.open(engine_log).run_record()
    assert run is not None
    assert run["steps"] == sphlog.open(engine_log).frame_steps()[-1]
    assert run["wall_s"] > 0 and isinstance(run["results"], dict)
    assert run["end"] in ("t_end",) or run["end"].startswith("stopped")


def test_walls(engine_log: Path) -> None:
    """The walls channel: written with the first frame; both scenes are closed boxes (the heat
    plate's edges at 0 and 1 m, the dam break's 4 m x 4 m tank, its default treatment being
    reflection planes all round)."""
    log = sphlog.open(engine_log)
    assert log.channels[sphlog.WALLS_TOPIC].schema == "sph.Walls"
    assert log.wall_times()[0] == log.frame_times()[0]  # written with the first frame
    walls = log.walls()
    for w in walls:
        assert set(w) == {"name", "points", "closed"}
        assert w["points"].ndim == 2 and w["points"].shape[1] == 2 and w["points"].dtype == np.float64
        assert isinstance(w["closed"], bool) and isinstance(w["name"], str)
    side = 1.0 if log.case == "heat-plate" else 4.0
    assert len(walls) == 1 and walls[0]["closed"]
    corners = {tuple(p) for p in walls[0]["points"]}
    assert corners == {(0.0, 0.0), (side, 0.0), (side, side), (0.0, side)}
    # Fixed walls are written once; asking at the last frame's time gives the same.
    assert len(log.wall_times()) == 1
    assert len(log.walls(time=log.frame_times()[-1])) == len(walls)


def test_moving_walls_follow_the_piston(sph: Path, tmp_path: Path) -> None:
    """A piston wavemaker's wall (resting at x = 0) is logged again with each frame after it
    moved, where the piston's particles are: each is displaced from its rest position by the
    wall line's x (the same motion places both, so to rounding)."""
    scene = REPO / "cases" / "examples" / "piston-wavemaker.ron"
    log = sphlog.open(run_sph(sph, ["run", str(scene), "--set", "t_end=0.1", "--quiet"], tmp_path))
    times = log.wall_times()
    assert len(times) == len(log) and (times == log.frame_times()).all()
    for frame in log.frames():
        walls = log.walls(frame.time)
        piston = [w for w in walls if abs(w["points"][0, 0] - w["points"][1, 0]) < 1e-12]
        assert len(piston) == 1, walls
        x_wall = piston[0]["points"][0, 0]
        moving = ~np.isnan(frame.fields["prescribed_motion"][:, 0])
        rest = frame.fields["prescribed_motion"][moving, 0]
        x = frame.fields["position"][moving, 0]
        # Every piston particle is displaced from its rest position by the wall's displacement.
        assert np.allclose(x - rest, x_wall - 0.0, rtol=0, atol=1e-12), (frame.step, x_wall)


def test_format1_log(sph: Path) -> None:
    engine = inspect(sph, FORMAT1_LOG)
    log = sphlog.open(FORMAT1_LOG)
    assert log.format == 1 and log.complete
    assert len(log) == engine["frames"] == 2
    assert log.run_record() is None
    assert log.scene["dt"] == 1e-5 and log.case == "heat-plate"
    for frame in log.frames():
        assert (frame.ids == -1).all() and "id" not in frame.fields
        assert len(frame) == engine["first_frame_particles"]
        assert kind_counts(frame) == engine["first_frame_kinds"]
        assert frame.fields["position"].shape == (len(frame), 2)


def test_format1_log_without_binary() -> None:
    log = sphlog.open(FORMAT1_LOG)
    assert log.format == 1 and len(log) == 2
    assert (log.frame(0).ids == -1).all()
    assert kind_counts(log.frame(0)) == {"thermal": 64, "virtual_type_i": 64}


def test_wall_path_closes_a_closed_wall(dam_log: Path) -> None:
    tank = sphlog.open(dam_log).walls()[0]
    path = sphlog.wall_path(tank)
    assert len(path) == len(tank["points"]) + 1 and (path[-1] == path[0]).all()
    open_wall = {"name": "w", "points": tank["points"], "closed": False}
    assert (sphlog.wall_path(open_wall) == tank["points"]).all()
