"""Is a TCP port free, and if not, who holds it (``coexplore up`` checks before starting).

The holder is read from ``/proc/net/tcp*`` (the listening socket's inode) and
``/proc/<pid>/fd`` (which process has that socket open); where ``/proc`` does not say
(another user's process, not Linux), the message says the port is taken without a name.
"""

from __future__ import annotations

import contextlib
import os
import socket
from pathlib import Path

_LISTEN = "0A"


def port_free(host: str, port: int) -> bool:
    """Whether a TCP server could listen on ``host:port`` now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError:
            return False
    return True


def _listening_inodes(port: int, proc: Path) -> set[str]:
    inodes: set[str] = set()
    for name in ("tcp", "tcp6"):
        with contextlib.suppress(OSError):
            for line in (proc / "net" / name).read_text().splitlines()[1:]:
                fields = line.split()
                if len(fields) < 10 or fields[3] != _LISTEN:
                    continue
                if int(fields[1].rsplit(":", 1)[1], 16) == port:
                    inodes.add(fields[9])
    return inodes


def port_holder(port: int, proc: Path = Path("/proc")) -> str | None:
    """``"pid 1234 (zenohd)"`` for the process listening on ``port``, or None."""
    inodes = _listening_inodes(port, proc)
    if not inodes:
        return None
    wanted = {f"socket:[{inode}]" for inode in inodes}
    for entry in proc.iterdir():
        if not entry.name.isdigit():
            continue
        with contextlib.suppress(OSError):
            for fd in (entry / "fd").iterdir():
                with contextlib.suppress(OSError):
                    if os.readlink(fd) in wanted:
                        command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").strip()
                        text = command.decode(errors="replace")[:80] or "?"
                        return f"pid {entry.name} ({text})"
    return None


def check_port(what: str, option: str, host: str, port: int) -> None:
    """Raise :class:`ValueError` naming the holder and ``option`` when the port is taken."""
    if not 1 <= port <= 65535:
        raise ValueError(f"{option} {port}: not a TCP port (1-65535)")
    if port_free(host, port):
        return
    holder = port_holder(port)
    by = f" by {holder}" if holder else " by another process"
    raise ValueError(
        f"{what} port {port} on {host} is taken{by}; choose a free one with {option} PORT "
        "(or join that router on purpose with --connect)"
    )
