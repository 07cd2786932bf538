"""The engine's MCAP logs as Python objects: :class:`Log` and :class:`Frame`."""

from __future__ import annotations

import base64
import json
import math
import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, Dict, Iterator, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

from mcap.records import Channel, Footer, Message, Metadata, Schema

from . import ron
from ._records import LogError, TruncatedLogWarning, Walker, read_chunk

FRAME_TOPIC = "/sph/frame"
STATS_TOPIC = "/sph/stats"
RUN_TOPIC = "/sph/run"
WALLS_TOPIC = "/sph/walls"

#: Names of the kind codes (index = code), as the engine's ``KIND_NAMES``.
KIND_NAMES: Tuple[str, ...] = (
    "other",
    "fluid",
    "virtual_type_i",
    "virtual_type_ii",
    "dynamic_boundary",
    "thermal",
)
#: Kind name -> code.
KIND_CODES: Dict[str, int] = {name: code for code, name in enumerate(KIND_NAMES)}
# The markers in the order the engine tests them (engine/src/components.rs, `kind_code`).
_KIND_ORDER = KIND_NAMES[1:]

PathLike = Union[str, "os.PathLike[str]"]
FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

# serde_json writes the frame's members in declaration order: the head is at the start.
_FRAME_HEAD = re.compile(
    rb'^\{"step":(\d+),"time":([-+0-9.eE]+),"dt":([-+0-9.eE]+),"particles":(\d+)[,}]'
)


@dataclass(frozen=True)
class ChannelInfo:
    """A channel of the log: its topic's schema and encodings, and how many messages it holds
    (in the part of the file that was read)."""

    schema: str
    schema_encoding: str
    message_encoding: str
    messages: int


@dataclass(frozen=True)
class Group:
    """A run of particles with one component set, as the frame stores them."""

    components: Tuple[str, ...]
    count: int
    #: Index of the group's first particle in the frame's arrays.
    start: int
    #: The group's kind code (see :data:`KIND_NAMES`).
    kind: int


@dataclass
class Frame:
    """One logged frame: the full particle state at one step.

    Arrays hold the particles in the log's storage order (group by group), the same order in
    every array of the frame. That order can change from frame to frame; follow a particle by
    :attr:`ids`.
    """

    #: Position of the frame in the log (0 = the first).
    index: int
    #: Time-step number.
    step: int
    #: Simulated time, s.
    time: float
    #: The time step that the next step will use, s.
    dt: float
    #: Kind code of each particle (1 fluid, 2 virtual_type_i, 3 virtual_type_ii,
    #: 4 dynamic_boundary, 5 thermal, 0 other): the first of those markers the particle has.
    kinds: IntArray
    #: Stable particle id of each particle; -1 where the log has none (logs of format 1).
    ids: IntArray
    #: Field name -> float64 array of shape (n, k), k the field's width (``position`` (n, 2),
    #: ``pressure`` (n, 1), ...). NaN for particles that do not carry the field.
    fields: Dict[str, FloatArray]
    #: Field name -> the names of its k values (``position`` -> ``["position.x", "position.y"]``).
    labels: Dict[str, List[str]]
    #: The groups of particles, in storage order.
    groups: List[Group] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.kinds.shape[0])

    @property
    def particles(self) -> int:
        """Number of particles."""
        return len(self)

    def kind_mask(self, kind: Union[str, int]) -> npt.NDArray[np.bool_]:
        """Boolean mask of the particles of one kind, by name (``"fluid"``) or code."""
        code = KIND_CODES[kind] if isinstance(kind, str) else int(kind)
        mask: npt.NDArray[np.bool_] = self.kinds == code
        return mask

    def __repr__(self) -> str:
        names = ", ".join(self.fields)
        return (
            f"Frame(index={self.index}, step={self.step}, time={self.time!r}, "
            f"particles={len(self)}, fields=[{names}])"
        )


@dataclass(frozen=True)
class _FrameEntry:
    step: int
    time: float
    dt: float
    particles: int
    offset: int
    record: int


class Log:
    """An engine log (``run.mcap``, or a killed run's ``run.mcap.part``), opened for reading.

    Opening reads the file once, through: it keeps the metadata, the stats, the run record and
    the walls (all small) and, for the frames, only where each one is; frames are decoded when
    asked for (:meth:`frames`, :meth:`frame`), one at a time. A log cut short is read up to its
    last complete record, with a :class:`TruncatedLogWarning` saying where it was cut.

    Use as a context manager, or call :meth:`close`, to close the file early.
    """

    def __init__(self, path: PathLike, *, _stacklevel: int = 2) -> None:
        self.path = Path(path)
        if not self.path.exists():
            part = Path(str(self.path) + ".part")
            hint = f" (a killed run left {part}: open that)" if part.exists() else ""
            raise FileNotFoundError(f"no such log: {self.path}{hint}")
        self._f: Optional[BinaryIO] = None
        #: Metadata records by name (``scene``: ``name``, ``ron``, ``engine``, ``format``).
        self.metadata: Dict[str, Dict[str, str]] = {}
        #: Every channel that has messages in the part read, by topic.
        self.channels: Dict[str, ChannelInfo] = {}
        #: Why reading stopped before the end of a properly closed file (``None`` if it did not).
        self.truncated: Optional[str] = None
        self._frames: List[_FrameEntry] = []
        self._stats: List[Dict[str, Any]] = []
        self._run: Optional[Dict[str, Any]] = None
        self._walls: List[Tuple[int, float, List[Dict[str, Any]]]] = []
        self._scene: Optional[Dict[str, Any]] = None
        self._chunk_cache: Tuple[int, List[Tuple[int, Any]]] = (-1, [])
        self._scan()
        if self.truncated is not None:
            warnings.warn(self.truncated, TruncatedLogWarning, stacklevel=_stacklevel)

    # -- reading ----------------------------------------------------------------------------

    def _file(self) -> BinaryIO:
        if self._f is None or self._f.closed:
            self._f = self.path.open("rb")
        return self._f

    def close(self) -> None:
        """Close the file (it is opened again if a frame is read later)."""
        if self._f is not None:
            self._f.close()
            self._f = None

    def __enter__(self) -> "Log":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    def _scan(self) -> None:
        f = self._file()
        size = os.fstat(f.fileno()).st_size
        schemas: Dict[int, Tuple[str, str]] = {}
        channels: Dict[int, Channel] = {}
        counts: Dict[str, int] = {}
        walker = Walker(f, size)
        problem: Optional[Tuple[int, str]] = None
        for offset, index, rec in walker:
            if isinstance(rec, Schema):
                schemas[rec.id] = (rec.name, rec.encoding)
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Metadata):
                self.metadata[rec.name] = dict(rec.metadata)
            elif isinstance(rec, Footer):
                pass
            elif isinstance(rec, Message):
                c = channels.get(rec.channel_id)
                if c is None:
                    problem = (offset, f"a message on undeclared channel {rec.channel_id}")
                    break
                try:
                    self._take(c.topic, rec.data, offset, index)
                except (ValueError, KeyError, TypeError) as e:
                    problem = (offset, f"a {c.topic} message does not decode ({e})")
                    break
                if c.topic not in self.channels:
                    name, enc = schemas.get(c.schema_id, ("", ""))
                    self.channels[c.topic] = ChannelInfo(name, enc, c.message_encoding, 0)
                counts[c.topic] = counts.get(c.topic, 0) + 1
        for topic, n in counts.items():
            info = self.channels[topic]
            self.channels[topic] = ChannelInfo(
                info.schema, info.schema_encoding, info.message_encoding, n
            )
        stop = walker.stop
        if problem is not None:
            where, reason = problem
        elif stop is not None:
            where, reason = stop.offset, stop.reason
        else:
            return
        if self._frames:
            last = self._frames[-1]
            kept = (
                f"read up to there: {_count(len(self._frames), 'frame')}, the last at step {last.step}, "
                f"t = {last.time:.6g} s"
            )
        else:
            kept = "it holds no complete frame"
        self.truncated = (
            f"{self.path}: the log was cut short at byte {where} of {size} ({reason}); {kept}"
        )

    def _take(self, topic: str, data: bytes, offset: int, index: int) -> None:
        if topic == FRAME_TOPIC:
            m = _FRAME_HEAD.match(data[:256])
            if m:
                step, time, dt, n = int(m[1]), float(m[2]), float(m[3]), int(m[4])
            else:
                head = json.loads(data)
                step, time, dt, n = (int(head["step"]), float(head["time"]),
                                     float(head["dt"]), int(head["particles"]))
            self._frames.append(_FrameEntry(step, time, dt, n, offset, index))
        elif topic == STATS_TOPIC:
            self._stats.append(json.loads(data))
        elif topic == RUN_TOPIC:
            self._run = json.loads(data)
        elif topic == WALLS_TOPIC:
            msg = json.loads(data)
            walls = [
                {
                    "name": str(w.get("name", "")),
                    "points": np.asarray(w.get("points", []), dtype=np.float64).reshape(-1, 2),
                    "closed": bool(w.get("closed", False)),
                }
                for w in msg.get("walls", [])
            ]
            self._walls.append((int(msg.get("step", 0)), float(msg.get("time", 0.0)), walls))

    # -- the scene --------------------------------------------------------------------------

    @property
    def complete(self) -> bool:
        """Whether the file was read to its footer (a run that ended and closed its log)."""
        return self.truncated is None

    @property
    def scene_ron(self) -> str:
        """The scene as RON text, as the run used it (overrides applied); "" if the log has none."""
        return self.metadata.get("scene", {}).get("ron", "")

    @property
    def scene(self) -> Dict[str, Any]:
        """The scene parsed from :attr:`scene_ron` into dicts, lists and numbers (see
        :mod:`sphlog.ron`): ``scene["dt"]``, ``scene["t_end"]``, ``scene["frame_every"]``,
        ``scene["stats_every"]``, and ``scene["case"]``, the case's parameters with its RON name
        under ``"name"`` (``"heat_plate"``, ``"fluid"``). Raises :class:`sphlog.RonError` where
        the text is beyond this reader (:attr:`scene_ron` has it all)."""
        if self._scene is None:
            text = self.scene_ron
            value = ron.loads(text) if text.strip() else {}
            self._scene = value if isinstance(value, dict) else {"value": value}
        return self._scene

    @property
    def case(self) -> Optional[str]:
        """The case's name as the engine gives it (``"heat-plate"``, ``"dam-break"``, ``"fluid"``
        for a free-form scene): the ``scene`` metadata's ``name``, else the RON variant's name."""
        name = self.metadata.get("scene", {}).get("name")
        if name:
            return name
        case = self.scene.get("case") if self.scene_ron else None
        if isinstance(case, dict):
            return case.get("name", case.get("variant"))
        return case if isinstance(case, str) else None

    @property
    def format(self) -> int:
        """The log format (the ``scene`` metadata's ``format``; 1 for logs written before it)."""
        try:
            return int(self.metadata.get("scene", {}).get("format", 1))
        except ValueError:
            return 1

    @property
    def engine(self) -> Optional[str]:
        """The engine that wrote the log (``"sph-engine 0.1.0"``), if it says."""
        return self.metadata.get("scene", {}).get("engine")

    # -- frames -----------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self._frames)

    def __iter__(self) -> Iterator[Frame]:
        return self.frames()

    def frame_times(self) -> FloatArray:
        """The simulated time of every frame, s."""
        return np.array([e.time for e in self._frames], dtype=np.float64)

    def frame_steps(self) -> IntArray:
        """The step number of every frame."""
        return np.array([e.step for e in self._frames], dtype=np.int64)

    def frame_at(self, time: float) -> int:
        """Index of the last frame at or before ``time`` (the first frame if none is).

        Logged times are sums of time steps (0.04000000000000012 for 0.04): a frame counts as
        at ``time`` within a relative 1e-9."""
        times = self.frame_times()
        k = int(np.searchsorted(times, _slack(time), side="right")) - 1
        return max(k, 0)

    def frames(self) -> Iterator[Frame]:
        """Every frame, in order, decoded one at a time (only one frame is in memory at once)."""
        for k in range(len(self._frames)):
            yield self.frame(k)

    def frame(self, k: int) -> Frame:
        """Frame ``k`` (negative counts from the end: ``frame(-1)`` is the last)."""
        n = len(self._frames)
        if not -n <= k < n:
            raise IndexError(f"no frame {k}: the log has {n} frames")
        k %= n
        e = self._frames[k]
        offset, records = self._chunk_cache
        if offset != e.offset:
            records = read_chunk(self._file(), e.offset)
            self._chunk_cache = (e.offset, records)
        rec = dict(records)[e.record]
        try:
            return _decode_frame(k, rec.data)
        except (ValueError, KeyError, TypeError) as err:
            raise LogError(f"{self.path}: frame {k} (step {e.step}): {err}") from None

    # -- stats, run record, walls -----------------------------------------------------------

    def stats(self, pandas: bool = False) -> Any:
        """The stats channel: a dict from each key to a numpy array over the stats records,
        ``step`` as int64 and every other key as float64, NaN where a record lacks the key (the
        engine leaves out NaN and infinite values). Keys: ``step``, ``time``, ``dt``, then the
        scene's own, sorted. ``pandas=True``: a ``pandas.DataFrame`` of the same columns."""
        keys = ["step", "time", "dt"]
        others = sorted({k for r in self._stats for k in r} - set(keys))
        out: Dict[str, np.ndarray] = {}
        for k in keys + others:
            col = [r.get(k) for r in self._stats]
            if k == "step":
                out[k] = np.array([-1 if v is None else v for v in col], dtype=np.int64)
            else:
                out[k] = np.array(
                    [math.nan if not isinstance(v, (int, float)) else v for v in col],
                    dtype=np.float64,
                )
        if not pandas:
            return out
        try:
            import pandas as pd  # type: ignore[import-untyped, unused-ignore]
        except ImportError:
            raise ImportError(
                "log.stats(pandas=True) needs pandas, which is not installed: "
                "pip install pandas (or pip install './python[pandas]'); "
                "log.stats() gives the same columns as numpy arrays"
            ) from None
        return pd.DataFrame(out)

    def run_record(self) -> Optional[Dict[str, Any]]:
        """The ``/sph/run`` message (wall time, steps, how the run ended, its named results), or
        ``None`` where the run did not write it (a killed run, a log of format 1)."""
        return None if self._run is None else json.loads(json.dumps(self._run))

    def wall_times(self) -> FloatArray:
        """The simulated time of every ``/sph/walls`` message, s (empty where the log has none)."""
        return np.array([t for _, t, _ in self._walls], dtype=np.float64)

    def walls(self, time: Optional[float] = None) -> List[Dict[str, Any]]:
        """The walls as the log holds them (channel ``/sph/walls``): each a dict with ``name``,
        ``points`` (float64 array of shape (m, 2), m) and ``closed`` (whether the last point joins
        the first). ``time=None``: the first walls message (written with the first frame);
        otherwise the latest at or before ``time`` (within a relative 1e-9, as
        :meth:`frame_at`; the first where none is that early). An empty list where the log has
        no walls channel."""
        if not self._walls:
            return []
        chosen = self._walls[0]
        if time is not None:
            limit = _slack(time)
            for entry in self._walls:
                if entry[1] <= limit:
                    chosen = entry
                else:
                    break
        return [{"name": w["name"], "points": w["points"].copy(), "closed": w["closed"]}
                for w in chosen[2]]

    def __repr__(self) -> str:
        state = "complete" if self.complete else "cut short"
        return f"Log({str(self.path)!r}, case={self.case!r}, frames={len(self)}, {state})"


def wall_path(wall: Dict[str, Any]) -> FloatArray:
    """A wall's vertices as a path to draw, shape (m, 2): the first vertex repeated at the end
    where the wall is closed (``plt.plot(*sphlog.wall_path(w).T)`` draws every side)."""
    points: FloatArray = np.asarray(wall["points"], dtype=np.float64)
    if wall.get("closed") and len(points) > 1:
        points = np.vstack([points, points[:1]])
    return points


def _decode_frame(index: int, data: bytes) -> Frame:
    msg = json.loads(data)
    labels: Dict[str, List[str]] = {k: list(v) for k, v in msg["fields"].items()}
    groups = msg["groups"]
    n = sum(int(g["count"]) for g in groups)
    if n != int(msg["particles"]):
        raise ValueError(f"the groups hold {n} particles, the frame says {msg['particles']}")
    fields = {
        name: np.full((n, len(ls)), np.nan, dtype=np.float64) for name, ls in labels.items() if ls
    }
    kinds = np.zeros(n, dtype=np.int64)
    out_groups: List[Group] = []
    start = 0
    for g in groups:
        count = int(g["count"])
        components = tuple(g["components"])
        kind = next((KIND_CODES[m] for m in _KIND_ORDER if m in components), 0)
        kinds[start : start + count] = kind
        columns = g["columns"]
        for name in components:
            width = len(labels.get(name, ()))
            if width and name not in columns:
                raise ValueError(f"group {list(components)} lacks the column `{name}`")
        for name, text in columns.items():
            if name not in fields:
                raise ValueError(f"column `{name}` is not among the frame's fields")
            raw = base64.b64decode(text, validate=True)
            width = fields[name].shape[1]
            if len(raw) != 8 * count * width:
                raise ValueError(
                    f"column `{name}` holds {len(raw)} bytes for {count} particles of "
                    f"{width} f64 values"
                )
            fields[name][start : start + count] = np.frombuffer(raw, dtype="<f8").reshape(count, width)
        out_groups.append(Group(components, count, start, kind))
        start += count
    if "id" in fields:
        raw_ids = fields["id"][:, 0]
        ids = np.where(np.isnan(raw_ids), -1, raw_ids).astype(np.int64)
    else:
        ids = np.full(n, -1, dtype=np.int64)
    return Frame(
        index=index,
        step=int(msg["step"]),
        time=float(msg["time"]),
        dt=float(msg["dt"]),
        kinds=kinds,
        ids=ids,
        fields=fields,
        labels=labels,
        groups=out_groups,
    )


def _slack(time: float) -> float:
    """``time`` and a little more: logged times carry the rounding of a sum of steps."""
    return time + 1e-9 * max(abs(time), 1e-9)


def _count(n: int, what: str) -> str:
    return f"{n} {what}" if n == 1 else f"{n} {what}s"


def open(path: PathLike) -> Log:  # noqa: A001 - sphlog.open, by design
    """Open an engine log (``run.mcap``, or a killed run's ``run.mcap.part``).

    Raises :class:`FileNotFoundError` where there is no such file and :class:`sphlog.LogError`
    where the file is not MCAP; a log cut short opens with a :class:`sphlog.TruncatedLogWarning`
    saying where it ends, and reads up to its last complete frame.
    """
    return Log(path, _stacklevel=3)
