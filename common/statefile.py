"""What a service keeps in ``Settings.state_dir`` to resume after a restart
(the launcher's supervisor restarts a service that dies; README "What coexplore up does").

One file per service and robot, ``<state_dir>/<service>_<robot>.state``: a pickle of
``{"format", "service", "episode", "stamp_s", "state"}``. It is written to a temporary
file and renamed over the old one, so a process killed during a write leaves the previous
file whole (as the mapping and mission files; a power cut is not guarded against); a
state unchanged since the last write is not written again. It is read back only for the
same service and episode (an empty episode id, a service started by hand, matches any),
and taken (:class:`PendingResume`) only if it is of the past of the episode running now.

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
        self._written: bytes | None = None

    def save(self, state: Any, stamp_s: float) -> None:
        """Write ``state`` (picklable) atomically, unless it is what was written last
        (the file then keeps the stamp at which the state was last different)."""
        pickled = pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)
        if pickled == self._written:
            return
        payload = pickle.dumps(
            {
                "format": STATE_FORMAT,
                "service": self.service,
                "episode": self.episode,
                "stamp_s": float(stamp_s),
                "state": pickled,
            },
            protocol=pickle.HIGHEST_PROTOCOL,
        )
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_bytes(payload)
        os.replace(tmp, self.path)
        self._written = pickled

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
            return Resumed(pickle.loads(data["state"]), float(data["stamp_s"]))
        except Exception as exc:  # a corrupt or foreign file: start afresh, say why
            log.warning("cannot resume from %s (%s); starting afresh", self.path, exc)
            return None


class PendingResume:
    """A state read at start-up, held until the service's first tick: taken then only if
    it is of this episode's past. A saved stamp later than the first tick's means the clock
    started again (a new episode on a reused state directory): the state is dropped."""

    def __init__(self, saved: Resumed | None, what: str) -> None:
        self.saved = saved
        self.what = what

    @property
    def stamp_s(self) -> float | None:
        """The sim time [s] the held state was saved at (None: nothing held)."""
        return self.saved.stamp_s if self.saved is not None else None

    def take(self, first_stamp_s: float) -> Any | None:
        """The held state for a first tick at ``first_stamp_s`` [s], or None; held once."""
        saved, self.saved = self.saved, None
        if saved is None:
            return None
        if first_stamp_s + 1e-6 < saved.stamp_s:
            log.info(
                "saved %s of %.1f s, clock at %.1f s: a new episode, starting afresh",
                self.what,
                saved.stamp_s,
                first_stamp_s,
            )
            return None
        return saved.state
