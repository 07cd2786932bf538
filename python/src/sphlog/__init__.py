"""Read the SPH engine's MCAP logs with numpy.

>>> import sphlog
>>> log = sphlog.open("out/heat-plate/run.mcap")
>>> log.scene["dt"], log.case, len(log)
>>> frame = log.frame(-1)
>>> frame.fields["position"].shape, frame.fields["temperature"][:, 0]
>>> log.stats()["max_dTdt"]

See :func:`open`, :class:`Log` and :class:`Frame`.
"""

from ._log import (
    FRAME_TOPIC,
    KIND_CODES,
    KIND_NAMES,
    RUN_TOPIC,
    STATS_TOPIC,
    WALLS_TOPIC,
    ChannelInfo,
    Frame,
    Group,
    Log,
    open,
    wall_path,
)
from ._records import LogError, TruncatedLogWarning
from .ron import RonError

__version__ = "0.1.0"

__all__ = [
    "open",
    "wall_path",
    "Log",
    "Frame",
    "Group",
    "ChannelInfo",
    "LogError",
    "TruncatedLogWarning",
    "RonError",
    "KIND_NAMES",
    "KIND_CODES",
    "FRAME_TOPIC",
    "STATS_TOPIC",
    "RUN_TOPIC",
    "WALLS_TOPIC",
]
