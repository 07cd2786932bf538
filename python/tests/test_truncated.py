"""Logs cut short (a killed run's `.part` file) or damaged: read up to the last complete frame,
with a clear warning, never an exception from inside the MCAP reader."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import sphlog
from conftest import inspect


def cut(src: Path, dst: Path, size: int) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[:size])
    return dst


def same_frame(a: sphlog.Frame, b: sphlog.Frame) -> bool:
    return (
        (a.step, a.time, a.dt) == (b.step, b.time, b.dt)
        and np.array_equal(a.kinds, b.kinds)
        and np.array_equal(a.ids, b.ids)
        and a.fields.keys() == b.fields.keys()
        and all(a.fields[k].tobytes() == b.fields[k].tobytes() for k in a.fields)
    )


@pytest.mark.parametrize("fraction", [0.2, 0.5, 0.8, 0.999])
def test_part_log_reads_up_to_the_cut(
    sph: Path, heat_log: Path, tmp_path: Path, fraction: float
) -> None:
    full = sphlog.open(heat_log)
    size = heat_log.stat().st_size
    part = cut(heat_log, tmp_path / "run.mcap.part", int(size * fraction))
    with pytest.warns(sphlog.TruncatedLogWarning, match=r"cut short at byte \d+ of \d+") as rec:
        log = sphlog.open(part)
    message = str(rec[0].message)
    assert str(part) in message and "frame" in message
    assert not log.complete and log.truncated == message
    engine = inspect(sph, part)
    assert engine["complete"] is False
    assert len(log) == engine["frames"]
    assert len(log.stats()["step"]) == engine["stats"]
    assert 0 < len(log) <= len(full)
    if fraction < 0.99:
        assert len(log) < len(full) and log.run_record() is None
    for k, frame in enumerate(log.frames()):
        assert same_frame(frame, full.frame(k)), k
    # The stats read are the full log's first ones.
    n = len(log.stats()["step"])
    assert np.array_equal(log.stats()["time"], full.stats()["time"][:n])
    assert log.scene == full.scene


def test_cut_after_the_magic(heat_log: Path, tmp_path: Path) -> None:
    part = cut(heat_log, tmp_path / "run.mcap.part", 8)
    with pytest.warns(sphlog.TruncatedLogWarning, match="no complete frame"):
        log = sphlog.open(part)
    assert len(log) == 0 and list(log.frames()) == [] and log.walls() == []
    assert len(log.stats()["step"]) == 0
    assert log.scene_ron == "" and log.scene == {}


def test_cut_inside_the_header(heat_log: Path, tmp_path: Path) -> None:
    part = cut(heat_log, tmp_path / "run.mcap.part", 13)
    with pytest.warns(sphlog.TruncatedLogWarning):
        assert len(sphlog.open(part)) == 0


def test_every_cut_point_is_safe(heat_log: Path, tmp_path: Path) -> None:
    """Cut at 60 places across the file: each opens (a warning at most) and its frames decode."""
    data = heat_log.read_bytes()
    full = sphlog.open(heat_log)
    counts = []
    # Up to the closing magic (8 bytes): a file that lacks only that has every record.
    for size in np.linspace(8, len(data) - 9, 60).astype(int):
        part = tmp_path / "run.mcap.part"
        part.write_bytes(data[:size])
        with warnings.catch_warnings():
            warnings.simplefilter("error", sphlog.TruncatedLogWarning)
            with pytest.raises(sphlog.TruncatedLogWarning):
                sphlog.open(part)
        with pytest.warns(sphlog.TruncatedLogWarning):
            log = sphlog.open(part)
        counts.append(len(log))
        if len(log):
            assert same_frame(log.frame(-1), full.frame(len(log) - 1))
    assert counts == sorted(counts) and counts[-1] == len(full)
    part.write_bytes(data[:-1])
    assert sphlog.open(part).complete


def chunk_spans(data: bytes) -> list:
    """(start, end) of each top-level chunk record (opcode 0x06) of an MCAP file."""
    spans, pos = [], 8
    while pos + 9 <= len(data):
        opcode = data[pos]
        length = int.from_bytes(data[pos + 1 : pos + 9], "little")
        if opcode == 0x06:
            spans.append((pos, pos + 9 + length))
        if opcode == 0x02:  # the footer
            break
        pos += 9 + length
    return spans


def test_damaged_chunk(heat_log: Path, tmp_path: Path) -> None:
    """Bytes flipped inside a chunk's compressed data: the frames before the damaged chunk."""
    data = bytearray(heat_log.read_bytes())
    spans = chunk_spans(bytes(data))
    assert len(spans) > 4
    start, end = spans[len(spans) // 2]
    data[end - 40 : end - 24] = bytes(b ^ 0xFF for b in data[end - 40 : end - 24])
    bad = tmp_path / "damaged.mcap"
    bad.write_bytes(bytes(data))
    with pytest.warns(sphlog.TruncatedLogWarning, match="cut short"):
        log = sphlog.open(bad)
    full = sphlog.open(heat_log)
    assert 0 < len(log) < len(full)
    for k, frame in enumerate(log.frames()):
        assert same_frame(frame, full.frame(k))


def test_a_complete_log_does_not_warn(heat_log: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        log = sphlog.open(heat_log)
    assert log.complete and log.truncated is None


def test_not_a_log(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"hello, this is not MCAP")
    with pytest.raises(sphlog.LogError, match="not an MCAP file"):
        sphlog.open(junk)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(sphlog.LogError, match="not an MCAP file"):
        sphlog.open(empty)


def test_missing_log_names_the_part_file(heat_log: Path, tmp_path: Path) -> None:
    shutil.copy(heat_log, tmp_path / "run.mcap.part")
    with pytest.raises(FileNotFoundError, match=r"run\.mcap\.part"):
        sphlog.open(tmp_path / "run.mcap")
    with pytest.raises(FileNotFoundError):
        sphlog.open(tmp_path / "nothing.mcap")
