"""What a service keeps in ``Settings.state_dir`` to resume after a restart
(the launcher's supervisor restarts a service that dies; README "What coexplore up does").

One file per service and robot, ``<state_dir>/<service>_<robot>.state``: a pickle of
``{"format", "service", "episode", "stamp_s", "state"}``. It is written to a temporary
file, flushed to disk and renamed over the old one, so a kill during a write leaves the
previous file whole; it is read back only for the same service and episode (an empty
episode id, a service started by hand, matches any).

Pickle runs code on load: the state directory is the robot's own (``coexplore up``
creates it private to the user; compose mounts a named volume), never a shared or
downloaded folder.
"""

from __future__ import annotations

import logging
import os
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

#: The layout of the file; a file of another format is ignored (the service starts afresh).
STATE_FORMAT = 1


@dataclass(frozen=True)
class Resumed:
    """A state read back: the service's object and the sim time [s] it was saved at."""

    state: Any
    stamp_s: float


class StateFile:
    """The state file of one service (see the module docstring)."""

    def __init__(
        self, state_dir: str | os.PathLike[str], service: str, robot_id: str, episode: str
    ) -> None:
        self.path = Path(state_dir) / f"{service}_{robot_id}.state"
        self.service = service
        self.episode = episode

    def save(self, state: Any, stamp_s: float) -> None:
        """Write ``state`` (picklable) atomically."""
        payload = pickle.dumps(
            {
                "format": STATE_FORMAT,
                "service": self.service,
                "episode": self.episode,
                "stamp_s": float(stamp_s),
                "state": state,
            },
            protocol=pickle.HIGHEST_PROTOCOL,
        )
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        with open(tmp, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path)

    def load(self) -> Resumed | None:
        """The saved state of this service and episode, or None (nothing saved, another
        episode's, or unreadable: said in the log, never raised)."""
        if not self.path.exists():
            return None
        try:
            data = pickle.loads(self.path.read_bytes())
            if not isinstance(data, dict) or data.get("format") != STATE_FORMAT:
                raise ValueError("not a state file of this format")
            if data.get("service") != self.service:
                raise ValueError(f"the state of {data.get('service')!r}")
            saved = str(data.get("episode", ""))
            if self.episode and saved and saved != self.episode:
                log.info("%s holds episode %s's state; starting afresh", self.path, saved)
                return None
            return Resumed(data["state"], float(data["stamp_s"]))
        except Exception as exc:  # a corrupt or foreign file: start afresh, say why
            log.warning("cannot resume from %s (%s); starting afresh", self.path, exc)
            return None
