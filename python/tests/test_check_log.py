"""What tools/check_log.py checked, as tests: an independent read of the engine's logs with the
official `mcap` package's reader (not sphlog), compared with `sph inspect --json`.

Run on a heat plate and a dam break (the two logs CI checked with check_log.py)."""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Any, Dict

import pytest
from mcap.reader import make_reader

from conftest import inspect

EXPECTED = {
    "/sph/frame": "sph.Frame",
    "/sph/stats": "sph.Stats",
    "/sph/run": "sph.Run",
    "/particles": "foxglove.PointCloud",
}


def official_read(log: Path) -> Dict[str, Any]:
    with open(log, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, "a finished log has a summary section"
        first = None
        for _schema, _channel, message in reader.iter_messages(topics=["/sph/frame"]):
            first = json.loads(message.data)
            break
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    channels = {c.topic: c for c in summary.channels.values()}
    counts = {
        summary.channels[cid].topic: n
        for cid, n in summary.statistics.channel_message_counts.items()
    }
    return {"summary": summary, "channels": channels, "counts": counts, "first": first, "metadata": metadata}


@pytest.fixture
def read(engine_log: Path) -> Dict[str, Any]:
    return official_read(engine_log)


@pytest.mark.parametrize("topic", list(EXPECTED))
def test_channel_schema_and_encodings(read: Dict[str, Any], topic: str) -> None:
    assert topic in read["channels"], f"channel {topic} present"
    c = read["channels"][topic]
    schema = read["summary"].schemas[c.schema_id]
    assert schema.name == EXPECTED[topic]
    assert schema.encoding == "jsonschema"
    assert json.loads(schema.data)["title"] == EXPECTED[topic] or topic == "/particles"
    assert c.message_encoding == "json"


def test_message_counts_match_inspect(sph: Path, engine_log: Path, read: Dict[str, Any]) -> None:
    engine = inspect(sph, engine_log)
    for topic in EXPECTED:
        assert read["counts"].get(topic) == engine["channels"][topic]["messages"], topic
    assert read["counts"]["/sph/frame"] == engine["frames"]
    assert read["counts"]["/sph/stats"] == engine["stats"]


def test_first_frame_particles_match_inspect(sph: Path, engine_log: Path, read: Dict[str, Any]) -> None:
    first = read["first"]
    assert first is not None, "a first frame"
    assert first["particles"] == inspect(sph, engine_log)["first_frame_particles"]


def test_group_counts_add_up(read: Dict[str, Any]) -> None:
    first = read["first"]
    assert sum(g["count"] for g in first["groups"]) == first["particles"]


def test_columns_decode_to_count_times_fields(read: Dict[str, Any]) -> None:
    first = read["first"]
    for g in first["groups"]:
        for name, data in g["columns"].items():
            raw = base64.b64decode(data)
            assert len(raw) % 8 == 0
            assert len(raw) // 8 == g["count"] * len(first["fields"][name]), name
        # Every data component of the group has its column; markers have none.
        for name in g["components"]:
            assert (name in g["columns"]) == bool(first["fields"][name]), name


def test_scene_metadata_holds_the_ron(read: Dict[str, Any]) -> None:
    scene = read["metadata"].get("scene")
    assert scene is not None and "ron" in scene
    assert scene["ron"].strip() and scene["name"] and scene["format"] == "2"


def test_scene_attachment_is_the_ron(engine_log: Path, read: Dict[str, Any]) -> None:
    with open(engine_log, "rb") as f:
        attachments = {a.name: a for a in make_reader(f).iter_attachments()}
    assert attachments["scene.ron"].data.decode() == read["metadata"]["scene"]["ron"]
