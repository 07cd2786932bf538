#!/usr/bin/env python3
"""Independent check that the engine's logs are standard MCAP: read one with the official Python
`mcap` package (pip install mcap) and compare schemas, channels, message counts and the first
frame's particle count with what `sph inspect --json` says.

Usage: check_log.py LOG SPH_BINARY
"""
import base64
import json
import subprocess
import sys

from mcap.reader import make_reader

log, sph = sys.argv[1], sys.argv[2]
engine = json.loads(subprocess.check_output([sph, "inspect", "--json", log]))
failures = []
passed = 0


def check(ok, what):
    global passed
    if ok:
        passed += 1
    else:
        failures.append(what)
        print("FAILED:", what)


with open(log, "rb") as f:
    reader = make_reader(f)
    summary = reader.get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
    first = None
    for _schema, _channel, message in reader.iter_messages(topics=["/sph/frame"]):
        first = json.loads(message.data)
        break
    metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}

expected = {"/sph/frame": "sph.Frame", "/sph/stats": "sph.Stats", "/particles": "foxglove.PointCloud"}
for topic, schema in expected.items():
    check(topic in channels, f"channel {topic} present")
    if topic in channels:
        c = channels[topic]
        check(summary.schemas[c.schema_id].name == schema, f"{topic} has schema {schema}")
        check(summary.schemas[c.schema_id].encoding == "jsonschema", f"{topic} schema encoding jsonschema")
        check(c.message_encoding == "json", f"{topic} message encoding json")
        check(counts.get(topic) == engine["channels"][topic]["messages"],
              f"{topic}: {counts.get(topic)} messages, the engine says {engine['channels'][topic]['messages']}")
check(first is not None, "a first frame")
if first is not None:
    check(first["particles"] == engine["first_frame_particles"],
          f"first frame: {first['particles']} particles, the engine says {engine['first_frame_particles']}")
    total = sum(g["count"] for g in first["groups"])
    check(total == first["particles"], "group counts add up")
    # Every column decodes to count x fields f64 values.
    for g in first["groups"]:
        for name, data in g["columns"].items():
            n = len(base64.b64decode(data)) // 8
            check(n == g["count"] * len(first["fields"][name]), f"column {name} has count x fields values")
check("scene" in metadata and "ron" in metadata["scene"], "scene metadata with the RON text")

print(f"mcap-check: {passed} passed, {len(failures)} failed")
sys.exit(1 if failures else 0)
