"""Fixtures: the engine's binary, two tiny logs made with it, and a writer of synthetic logs.

The binary is ``$SPH_BIN``, or ``target/release/sph`` in the repository that holds this folder;
tests that need it are skipped, saying so, where it does not exist (build it with
``cargo build --release``).
"""

from __future__ import annotations

import base64
import json
import os
import subprocess
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
FORMAT1_LOG = REPO / "tests" / "fixtures" / "format1-heat-plate.mcap"

# The runs: a heat plate of 8 x 8 particles (about 0.3 s) and a coarse, short dam break.
HEAT_ARGS = ["run", "heat-plate", "--set", "n_p=8", "--quiet"]
DAM_ARGS = ["run", "dam-break", "--set", "dx=0.1", "--set", "t_end=0.05", "--quiet"]


def sph_path() -> Path:
    return Path(os.environ.get("SPH_BIN") or REPO / "target" / "release" / "sph")


@pytest.fixture(scope="session")
def sph() -> Path:
    """The engine's binary (skips the test where there is none)."""
    path = sph_path()
    if not path.is_file():
        pytest.skip(
            f"no sph binary at {path}: build it (cargo build --release) or set SPH_BIN"
        )
    return path


def run_sph(sph: Path, args: Sequence[str], out: Path) -> Path:
    """Run ``sph ARGS --out OUT`` and return the log it wrote."""
    proc = subprocess.run(
        [str(sph), *args, "--out", str(out)], capture_output=True, text=True, timeout=300
    )
    if proc.returncode != 0:
        raise AssertionError(
            f"sph {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
        )
    log = out / "run.mcap"
    assert log.is_file(), f"sph {' '.join(args)} wrote no {log}"
    return log


def inspect(sph: Path, log: Path) -> Dict[str, Any]:
    """What ``sph inspect --json LOG`` says."""
    out = subprocess.run(
        [str(sph), "inspect", "--json", str(log)],
        capture_output=True, text=True, timeout=120, check=True,
    ).stdout
    return json.loads(out)


@pytest.fixture(scope="session")
def heat_log(sph: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run_sph(sph, HEAT_ARGS, tmp_path_factory.mktemp("heat"))


@pytest.fixture(scope="session")
def dam_log(sph: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run_sph(sph, DAM_ARGS, tmp_path_factory.mktemp("dam"))


@pytest.fixture(params=["heat", "dam"])
def engine_log(request: pytest.FixtureRequest) -> Path:
    """Each of the two engine logs in turn."""
    return request.getfixturevalue(f"{request.param}_log")


# -- synthetic logs -------------------------------------------------------------------------


def frame_message(
    step: int,
    time: float,
    dt: float,
    groups: List[Dict[str, Any]],
    fields: Dict[str, List[str]],
    compact: bool = True,
) -> bytes:
    """A frame message as the engine writes it. Each group: ``components``, ``count`` and
    ``columns``, a dict from component to a float64 array of shape (count, k)."""
    out_groups = []
    for g in groups:
        cols = {
            name: base64.b64encode(np.asarray(a, dtype="<f8").tobytes()).decode()
            for name, a in sorted(g["columns"].items())
        }
        out_groups.append({"components": g["components"], "count": g["count"], "columns": cols})
    msg = {
        "step": step,
        "time": time,
        "dt": dt,
        "particles": sum(g["count"] for g in groups),
        "fields": fields,
        "groups": out_groups,
    }
    sep = (",", ":") if compact else (", ", ": ")
    return json.dumps(msg, separators=sep).encode()


def write_log(
    path: Path,
    frames: Sequence[bytes] = (),
    stats: Sequence[Dict[str, Any]] = (),
    walls: Sequence[Dict[str, Any]] = (),
    run: Optional[Dict[str, Any]] = None,
    scene: Optional[Dict[str, str]] = None,
) -> Path:
    """Write an MCAP log with the official writer, one chunk per frame as the engine does:
    walls and stats at a frame's time go in before it."""
    from mcap.writer import CompressionType, Writer

    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="", library="sphlog tests")
        ids = {}
        for topic, schema in [
            ("/sph/frame", "sph.Frame"),
            ("/sph/stats", "sph.Stats"),
            ("/sph/walls", "sph.Walls"),
            ("/sph/run", "sph.Run"),
        ]:
            sid = w.register_schema(name=schema, encoding="jsonschema", data=b"{}")
            ids[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        w.add_metadata("scene", scene if scene is not None else {"name": "test", "ron": "(dt: 0.1)", "format": "2"})

        def put(topic: str, t: float, data: bytes) -> None:
            ns = int(round(t * 1e9))
            w.add_message(channel_id=ids[topic], log_time=ns, data=data, publish_time=ns)

        pending_stats = list(stats)
        pending_walls = list(walls)
        t = 0.0
        for data in frames:
            try:
                t = json.loads(data)["time"]
            except ValueError:  # a broken frame, on purpose: at the time of the one before
                pass
            while pending_walls and pending_walls[0]["time"] <= t:
                wm = pending_walls.pop(0)
                put("/sph/walls", wm["time"], json.dumps(wm).encode())
            while pending_stats and pending_stats[0]["time"] <= t:
                s = pending_stats.pop(0)
                put("/sph/stats", s["time"], json.dumps(s).encode())
            put("/sph/frame", t, data)
            if hasattr(w, "flush"):  # one chunk per frame, as the engine's recorder flushes
                w.flush()
        for s in pending_stats:
            put("/sph/stats", s["time"], json.dumps(s).encode())
        if run is not None:
            put("/sph/run", 0.0, json.dumps(run).encode())
        w.finish()
    return path
