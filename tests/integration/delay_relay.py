"""A TCP relay that delays the bytes it passes by a fixed time (``tc netem delay`` for
kernels without netem): ``python delay_relay.py LISTEN_HOST LISTEN_PORT TARGET_HOST
TARGET_PORT DELAY_TO_CLIENT_S DELAY_TO_TARGET_S``. Order is kept; a chunk read at time t
is written at t + the delay of its direction [s]. Prints ``listening`` once the socket
accepts connections and, on SIGTERM, ``relayed N bytes`` (both directions) before it
exits."""

from __future__ import annotations

import asyncio
import signal
import sys

#: Bytes passed on, both directions.
RELAYED = [0]


async def _pump(reader: asyncio.StreamReader, writer: asyncio.StreamWriter, delay_s: float) -> None:
    loop = asyncio.get_running_loop()
    queue: asyncio.Queue[tuple[float, bytes]] = asyncio.Queue()

    async def deliver() -> None:
        while True:
            due, chunk = await queue.get()
            if not chunk:
                break
            wait = due - loop.time()
            if wait > 0:
                await asyncio.sleep(wait)  # the delay being injected
            writer.write(chunk)
            RELAYED[0] += len(chunk)
            await writer.drain()
        writer.close()

    sender = asyncio.create_task(deliver())
    try:
        while chunk := await reader.read(65536):
            queue.put_nowait((loop.time() + delay_s, chunk))
    except ConnectionError:
        pass
    queue.put_nowait((loop.time() + delay_s, b""))
    try:
        await sender
    except ConnectionError:
        pass


async def main(
    listen_host: str, listen_port: int, host: str, port: int, to_client_s: float, to_target_s: float
) -> None:
    async def relay(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            up_reader, up_writer = await asyncio.open_connection(host, port)
        except OSError:
            writer.close()
            return
        await asyncio.gather(
            _pump(reader, up_writer, to_target_s), _pump(up_reader, writer, to_client_s)
        )

    server = await asyncio.start_server(relay, listen_host, listen_port)
    stop = asyncio.Event()
    asyncio.get_running_loop().add_signal_handler(signal.SIGTERM, stop.set)
    print("listening", flush=True)
    async with server:
        await stop.wait()
    print(f"relayed {RELAYED[0]} bytes", flush=True)


if __name__ == "__main__":
    a = sys.argv[1:]
    asyncio.run(main(a[0], int(a[1]), a[2], int(a[3]), float(a[4]), float(a[5])))
