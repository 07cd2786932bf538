"""The Foxglove layout shipped in tools/foxglove/ names what the engine writes: the 3D panel's
topics are channels of a log, its colour field is a field of the point cloud, and every plotted
stat is a key of the stats channel of one of the cases (so a renamed stat breaks this test, not
a user's layout silently)."""

from __future__ import annotations

import json
from pathlib import Path

from mcap.reader import make_reader

from conftest import REPO

LAYOUT = REPO / "tools" / "foxglove" / "sph-layout.json"


def topics_and_stats(log: Path):
    with open(log, "rb") as f:
        summary = make_reader(f).get_summary()
    topics = {c.topic for c in summary.channels.values()}
    stats, cloud_fields = set(), set()
    with open(log, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=["/sph/stats", "/particles"]):
            msg = json.loads(message.data)
            if channel.topic == "/sph/stats":
                stats |= set(msg)
            else:
                cloud_fields |= {field["name"] for field in msg["fields"]}
    return topics, stats, cloud_fields


def test_layout_names_what_the_logs_hold(heat_log: Path, dam_log: Path) -> None:
    layout = json.loads(LAYOUT.read_text())
    panels = layout["configById"]
    three_d = panels["3D!sph-particles"]
    heat, dam = topics_and_stats(heat_log), topics_and_stats(dam_log)
    for topic in three_d["topics"]:
        assert topic in dam[0] and topic in heat[0], topic
    assert three_d["topics"]["/particles"]["colorField"] in dam[2]
    stats = heat[1] | dam[1]
    for name, panel in panels.items():
        for path in panel.get("paths", []):
            topic, _, key = path["value"].partition(".")
            assert topic == "/sph/stats" and key in stats, (name, path["value"])
    # The layout tree names only panels it configures.
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(panels)
