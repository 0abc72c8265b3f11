"""``coexplore bench bus``: ping-pong latency of our Bus against raw zenoh, and the
overhead of lockstep across processes against the same episode in one process.

Ping-pong: a second process echoes every ping; the pinger measures the round trip. Both
sides use raw zenoh (blocking FIFO channels in a thread, the plain zenoh-python way) or
both use :class:`common.bus.zenoh_bus.ZenohBus` (callbacks handed to asyncio). Both go
through the same local router, so the ratio isolates the cost of our layer.

Lockstep overhead: the default episode run by ``coexplore up`` (separate processes over
zenoh) and by the in-process runner (the same services over InMemoryBus), wall times
side by side, and whether both gave the same trajectory.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from bench.progress import Progress
from common import keys

PING = keys.bench_ping()
PONG = keys.bench_pong()


def _raw_session(endpoint: str) -> Any:
    import zenoh

    from common.bus.zenoh_bus import make_config
    from common.settings import BusParams

    return zenoh.open(make_config(BusParams(connect=(endpoint,))))


def _pong_raw(endpoint: str) -> None:
    session = _raw_session(endpoint)
    pub = session.declare_publisher(PONG)
    sub = session.declare_subscriber(PING)
    for sample in sub:
        payload = sample.payload.to_bytes()
        pub.put(payload)
        if payload == b"quit":
            break
    session.close()


async def _pong_bus(endpoint: str) -> None:
    from common.bus.zenoh_bus import open_bus
    from common.settings import BusParams

    bus = await open_bus(BusParams(connect=(endpoint,)))
    sub = bus.subscribe(PING)
    async for sample in sub:
        await bus.publish(PONG, sample.payload)
        if sample.payload == b"quit":
            break
    await bus.close()


def _ping_raw(endpoint: str, size: int, n: int) -> list[float]:
    import zenoh

    session = _raw_session(endpoint)
    pub = session.declare_publisher(PING, congestion_control=zenoh.CongestionControl.BLOCK)
    sub = session.declare_subscriber(PONG)
    payload = b"x" * size
    _warm_raw(pub, sub)
    rtts = []
    for _ in range(n):
        start = time.perf_counter()
        pub.put(payload)
        sub.recv()
        rtts.append(time.perf_counter() - start)
    pub.put(b"quit")
    session.close()
    return rtts


def _warm_raw(pub: Any, sub: Any) -> None:
    """Until the echo answers (declarations propagate asynchronously)."""
    while True:
        pub.put(b"warm")
        deadline = time.monotonic() + 0.2
        while time.monotonic() < deadline:
            reply = sub.try_recv()
            if reply is not None:
                while sub.try_recv() is not None:
                    pass
                return
            time.sleep(0.001)


async def _ping_bus(endpoint: str, size: int, n: int) -> list[float]:
    from common.bus.zenoh_bus import open_bus
    from common.settings import BusParams

    bus = await open_bus(BusParams(connect=(endpoint,)))
    sub = bus.subscribe(PONG)
    payload = b"x" * size
    while True:
        await bus.publish(PING, b"warm")
        try:
            await asyncio.wait_for(sub.__anext__(), 0.2)
            break
        except TimeoutError:
            continue
    while True:
        try:
            await asyncio.wait_for(sub.__anext__(), 0.05)
        except TimeoutError:
            break
    rtts = []
    for _ in range(n):
        start = time.perf_counter()
        await bus.publish(PING, payload)
        await sub.__anext__()
        rtts.append(time.perf_counter() - start)
    await bus.publish(PING, b"quit")
    await bus.close()
    return rtts


def _free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def ping_pong(sizes: list[int], n: int) -> list[dict[str, Any]]:
    from common.bus.zenoh_bus import open_router

    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    router = open_router((endpoint,))
    rows = []
    bar = Progress("ping-pong", total=len(sizes), unit="sizes")
    try:
        for size in sizes:
            bar.advance(detail=f"{size} B")
            row: dict[str, Any] = {"size_bytes": size, "round_trips": n}
            for kind in ("raw", "bus"):
                echo = subprocess.Popen(
                    [sys.executable, "-m", "bench.bus", "--pong", kind, "--endpoint", endpoint]
                )
                try:
                    if kind == "raw":
                        rtts = _ping_raw(endpoint, size, n)
                    else:
                        rtts = asyncio.run(_ping_bus(endpoint, size, n))
                finally:
                    echo.wait(timeout=10)
                rtts.sort()
                row[f"{kind}_median_us"] = 1e6 * statistics.median(rtts)
                row[f"{kind}_p90_us"] = 1e6 * rtts[int(0.9 * len(rtts))]
            row["ratio_median"] = row["bus_median_us"] / row["raw_median_us"]
            rows.append(row)
    finally:
        bar.close()
        router.close()  # type: ignore[no-untyped-call]
    return rows


def lockstep_overhead(seed: int) -> dict[str, Any]:
    """Wall time of the default episode across processes vs in one process."""
    from bench.episode import run_in_process

    start = time.perf_counter()
    in_process = run_in_process(seed=seed)
    in_process_s = time.perf_counter() - start
    start = time.perf_counter()
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "services.launcher.cli",
            "up",
            "--quiet",
            "--seed",
            str(seed),
            "--port",
            str(_free_port()),
            "--vlm-port",
            str(_free_port()),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    multi_s = time.perf_counter() - start
    import re

    episode = re.search(r"episode wall ([0-9.]+) s", proc.stdout)
    digest = re.search(r"trajectory\s+([0-9a-f]{64})", proc.stdout)
    multi_episode_s = float(episode.group(1)) if episode else float("nan")
    in_episode_s = in_process.summary.wall_time_s if in_process.summary else float("nan")
    return {
        "in_process_wall_s": in_process_s,
        "multi_process_wall_s": multi_s,
        "ratio": multi_s / in_process_s,
        "in_process_episode_s": in_episode_s,
        "multi_process_episode_s": multi_episode_s,
        "episode_ratio": multi_episode_s / in_episode_s,
        "same_trajectory": bool(
            digest
            and in_process.summary
            and digest.group(1) == in_process.summary.trajectory_sha256
        ),
        "sim_time_s": in_process.summary.sim_time_s if in_process.summary else None,
        "multi_process_exit_code": proc.returncode,
    }


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="coexplore bench bus", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer round trips, no episode")
    parser.add_argument("--json", type=Path, help="write the figures to this file")
    parser.add_argument("--pong", choices=("raw", "bus"), help=argparse.SUPPRESS)
    parser.add_argument("--endpoint", help=argparse.SUPPRESS)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.pong == "raw":
        _pong_raw(args.endpoint)
        return 0
    if args.pong == "bus":
        asyncio.run(_pong_bus(args.endpoint))
        return 0
    n = 300 if args.quick else 2000
    rows = ping_pong([64, 4096], n)
    print("ping-pong round trip over a local router (two processes)")
    print(
        f"{'size':>6} {'raw med us':>11} {'bus med us':>11} {'ratio':>6} "
        f"{'raw p90':>8} {'bus p90':>8}"
    )
    for r in rows:
        print(
            f"{r['size_bytes']:>6} {r['raw_median_us']:>11.0f} {r['bus_median_us']:>11.0f} "
            f"{r['ratio_median']:>6.2f} {r['raw_p90_us']:>8.0f} {r['bus_p90_us']:>8.0f}"
        )
    result: dict[str, Any] = {"ping_pong": rows}
    if not args.quick:
        overhead = lockstep_overhead(args.seed)
        result["lockstep"] = overhead
        o = overhead
        print(
            f"\nlockstep episode (seed {args.seed}, sim time {o['sim_time_s']} s)\n"
            f"  whole run:    in-process {o['in_process_wall_s']:.1f} s, multi-process "
            f"{o['multi_process_wall_s']:.1f} s (ratio {o['ratio']:.2f}; includes start-up)\n"
            f"  episode only: in-process {o['in_process_episode_s']:.1f} s, multi-process "
            f"{o['multi_process_episode_s']:.1f} s (ratio {o['episode_ratio']:.2f})\n"
            f"  same trajectory: {o['same_trajectory']}"
        )
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
