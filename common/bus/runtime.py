"""Runs a :class:`common.bus.service.Service` on a Bus, in lockstep or in real time.

Lockstep protocol (ARCHITECTURE.md §4; the README has the full description):

* The clock master (sim_bridge) publishes, for tick t, its data and then
  :class:`ClockTick` t, which names the last sequence number it published per topic.
* Every other participant handles t once it holds: the ClockTick t; for each of its
  inputs, the producer's watermark for ``t - lag`` and every message that watermark
  announces. It then runs ``on_tick`` (every ``period_ticks``), publishes its outputs and
  its :class:`Watermark` t, naming the last sequence number per topic it has published.
* The master starts tick t + 1 only after every participant's watermark for t (and the
  messages its own inputs announce) has arrived.

No message's arrival is ever inferred from another's (zenoh reorders across keys):
watermarks name sequence numbers and consumers wait for exactly those. Lost messages are
recovered: if a tick stalls, the master publishes it again, and a participant that sees a
tick again (one it has handled, or the one it waits on) publishes its last outputs and
watermark again; consumers drop duplicates by sequence number. The same service therefore
gives the same trajectory in one process (InMemoryBus) and across processes or machines
(zenoh), at any speed.

A participant that starts while the episode runs (restarted by the launcher's supervisor,
or by hand) joins at the first tick it sees: the master re-sends the tick it is stalled
on, everyone re-sends that tick's outputs, and the joiner takes, per input, exactly the
messages of the tick it joins at (``since`` < seq <= ``published`` of the producer's
watermark); what was published earlier is gone (the service resumes its own state from
its state file). A participant that sees tick 0 first starts as always.

In real time every service runs ``on_tick`` on a wall-clock timer with whatever arrived,
from the master's first clock tick on; its stamps follow the master's clock (the sim time
of the newest tick plus the wall time since, times the rate), so a service restarted
mid-episode keeps the episode's time base.

Nothing a sender chooses is trusted blindly. Messages of another episode
(``Header.episode``) are dropped. Sequence numbers are kept per publisher
(``Header.publisher``, one random id per process): a message far ahead of what its
publisher is expected to send next (``SEQ_WINDOW_*``) is dropped and counted, so a
forged sequence number can neither blind an input nor make a consumer skip real
messages; a publisher that keeps sending far ahead (a real gap, e.g. after a long
stall) is re-synchronised after ``SEQ_RESYNC`` such messages. The state kept per
publisher, per watermark producer and per future tick is bounded.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import secrets
import time
from collections import Counter
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field

from common import codec, keys
from common.bus.base import Bus, Closeable, Sample, Subscription
from common.bus.service import Input, Service, TickContext
from common.codec import DecodeError
from common.msgs import ClockTick, Header, Health, HealthStatus, Message, Watermark
from common.settings import Settings

log = logging.getLogger(__name__)

CLOCK_MASTER = "sim_bridge"

#: Topics whose payloads may be large (DROP congestion control, keep-last inboxes).
_LARGE_SUFFIXES = ("sensors/camera", "map/grid")


def _is_large(key: str) -> bool:
    return key.endswith(_LARGE_SUFFIXES)


#: How far [messages] beyond the expected sequence number a message may be: in lockstep
#: a producer is at most a tick or two ahead of what its watermarks announce; in real
#: time messages are lost only while a consumer or the link stalls.
SEQ_WINDOW_LOCKSTEP = 64
SEQ_WINDOW_REALTIME = 1000
#: Consecutive far-ahead messages from one publisher after which its count is adopted.
SEQ_RESYNC = 20
#: Publishers remembered per input (beyond this, one no watermark names is forgotten).
MAX_PUBLISHERS = 64
#: Messages held per input from publishers no watermark has named (a producer's first
#: messages, or strangers'); beyond this the oldest of them are dropped (counted).
MAX_UNANNOUNCED = 256
#: Ticks [count] ahead of the last handled one for which clock ticks and watermarks
#: are kept (before a participant's first tick: the newest this many).
TICK_WINDOW = 64
#: Messages [count] per input held, before a participant's first tick, from beyond the
#: sequence window (a joiner's inputs: their publishers' counts are already high).
MAX_JOIN_PENDING = 256


@dataclass
class _Stream:
    """One publisher's messages on one input: seq -> (arrival number, message)."""

    received: dict[int, tuple[int, Message]] = field(default_factory=dict)
    max_seq: int = -1
    consumed_seq: int = -1
    far_ahead: int = 0


@dataclass
class _InputState:
    spec: Input
    streams: dict[str, _Stream] = field(default_factory=dict)
    #: Highest sequence number announced on this key per publisher (watermarks).
    announced: dict[str, int] = field(default_factory=dict)
    #: Before the first tick: (publisher, seq, message) beyond the sequence window.
    join_pending: list[tuple[str, int, Message]] = field(default_factory=list)

    def stream(self, publisher: str) -> _Stream:
        s = self.streams.get(publisher)
        if s is None:
            if len(self.streams) >= MAX_PUBLISHERS:
                strangers = [p for p in self.streams if p not in self.announced]
                idle = [p for p in strangers if not self.streams[p].received]
                victims = idle or strangers or list(self.streams)
                del self.streams[victims[0]]
            s = self.streams[publisher] = _Stream()
        return s

    def trim_unannounced(self) -> int:
        """Drop the oldest messages of unannounced publishers beyond MAX_UNANNOUNCED;
        the count dropped."""
        held = [
            (arrival, p, seq)
            for p, st in self.streams.items()
            if p not in self.announced
            for seq, (arrival, _) in st.received.items()
        ]
        excess = len(held) - MAX_UNANNOUNCED
        if excess <= 0:
            return 0
        for _, p, seq in sorted(held)[:excess]:
            del self.streams[p].received[seq]
        return excess


@dataclass
class RunResult:
    """What a runtime did: ticks handled and its counters (malformed, duplicates, ...)."""

    service: str
    ticks: int
    counters: Counter[str]
    final: bool


class ServiceRuntime:
    """Drives one service: subscriptions, gating, outputs, watermarks, health."""

    def __init__(
        self,
        service: Service,
        bus: Bus,
        settings: Settings,
        *,
        resend_after_s: float = 0.5,
    ) -> None:
        self.service = service
        self.bus = bus
        self.settings = settings
        self.robot = settings.robot_id
        self.is_master = service.name == CLOCK_MASTER
        #: Who the master waits for at every tick (ClockParams.participants).
        self.participants = tuple(p for p in settings.clock.participants if p != service.name)
        self.resend_after_s = resend_after_s
        self.counters: Counter[str] = Counter()
        self.episode = settings.episode_id
        #: This process's publisher id (``Header.publisher``).
        self.publisher = secrets.token_hex(6)
        self._inputs = {spec.key: _InputState(spec) for spec in service.inputs}
        self._arrivals = 0
        self._next_seq: dict[str, int] = {}
        self._published: dict[str, int] = {}
        #: producer -> tick -> (publisher, last seq per topic, the same before the tick),
        #: for producers we gate on.
        self._watermarks: dict[str, dict[int, tuple[str, dict[str, int], dict[str, int]]]] = {}
        #: The tick a participant joined a running episode at (None: it started at 0).
        self.joined_at: int | None = None
        #: Real time: the master's newest clock stamp [s] and when it arrived (monotonic).
        self._clock_ref: tuple[float, float] | None = None
        #: The lockstep set (the clock master and the participants); settings are frozen.
        self._gated_producers = frozenset({CLOCK_MASTER, *settings.clock.participants})
        self._lockstep = settings.clock.mode == "lockstep"
        self._watched = self._gated_producers | {spec.producer for spec in service.inputs}
        self._ticks: dict[int, ClockTick] = {}
        self._changed = asyncio.Event()
        self._last_outbox: list[tuple[str, bytes]] = []
        self._last_tick_msg: bytes | None = None
        self._handled_tick = -1
        self._tasks: list[asyncio.Task[None]] = []
        self._closeables: list[Closeable | Subscription] = []
        self._stop = asyncio.Event()
        #: Set once every subscription, queryable and the liveliness token are declared.
        self.started = asyncio.Event()
        #: A bus that hands receivers the message with its bytes (InMemoryBus on a
        #: network that shares messages).
        self._publish_message: Callable[..., Awaitable[None]] | None = (
            getattr(bus, "publish_message", None)
            if getattr(bus, "shares_messages", False)
            else None
        )

    # ------------------------------------------------------------------ setup
    async def _start(self) -> None:
        for state in self._inputs.values():
            sub = self.bus.subscribe(state.spec.key)
            self._closeables.append(sub)
            self._tasks.append(asyncio.create_task(self._pump_input(sub, state)))
        wm_sub = self.bus.subscribe(keys.all_watermarks(self.robot))
        self._closeables.append(wm_sub)
        self._tasks.append(asyncio.create_task(self._pump_watermarks(wm_sub)))
        if not self.is_master:
            clock_sub = self.bus.subscribe(keys.clock(self.robot))
            self._closeables.append(clock_sub)
            self._tasks.append(asyncio.create_task(self._pump_clock(clock_sub)))
        for key, handler in self.service.queryables().items():
            self._closeables.append(await self.bus.serve(key, handler))
        self._closeables.append(
            await self.bus.declare_liveliness(keys.liveliness(self.robot, self.service.name))
        )
        self.started.set()

    async def _close(self) -> None:
        release = getattr(self.service, "aclose", None)
        if release is not None:
            try:
                await release()
            except Exception:
                log.exception("%s: closing failed", self.service.name)
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError, StopAsyncIteration):
                await task
        for item in reversed(self._closeables):
            with contextlib.suppress(Exception):
                await item.close()

    # ------------------------------------------------------------ receivers
    def _decode(
        self, sample: Sample, types: type[Message] | tuple[type[Message], ...]
    ) -> Message | None:
        shared = sample.message
        if shared is not None and isinstance(shared, types):
            return shared  # what decoding the bytes would give (a shared, frozen message)
        try:
            return codec.decode(sample.payload, types)
        except DecodeError as exc:
            self.counters["malformed"] += 1
            log.warning(
                "%s: dropped malformed message on %s: %s",
                self.service.name,
                sample.key,
                str(exc)[:200],
            )
            return None

    def _foreign(self, header: Header) -> bool:
        """A message of another episode (counted). An empty id on either side matches
        any: a service started by hand, or joining with ``--connect``, without one."""
        if self.episode and header.episode and header.episode != self.episode:
            self.counters["other_episode"] += 1
            return True
        return False

    def _lockstep_gated(self, producer: str) -> bool:
        return self._lockstep and producer in self._gated_producers

    def _accept(self, state: _InputState, header: Header, msg: Message) -> None:
        """File one decoded input message under its publisher (or count why not)."""
        stream = state.stream(header.publisher)
        if header.seq <= stream.consumed_seq or header.seq in stream.received:
            self.counters["duplicates"] += 1
            return
        if self._lockstep_gated(state.spec.producer):
            ref = max(stream.consumed_seq, state.announced.get(header.publisher, -1))
            window = SEQ_WINDOW_LOCKSTEP
        else:
            # A publisher's first message sets its count (a late joiner sees any seq).
            ref = stream.max_seq if stream.max_seq >= 0 else header.seq
            window = SEQ_WINDOW_REALTIME
        if header.seq > ref + window and self._before_first_tick():
            # A joiner's inputs: sorted out when it knows the tick it joins at.
            if len(state.join_pending) >= MAX_JOIN_PENDING:
                del state.join_pending[0]
                self.counters["unannounced_dropped"] += 1
            state.join_pending.append((header.publisher, header.seq, msg))
            self._changed.set()
            return
        if header.seq > ref + window:
            stream.far_ahead += 1
            if stream.far_ahead < SEQ_RESYNC or self._lockstep_gated(state.spec.producer):
                self.counters["seq_ahead"] += 1
                return
            # The publisher really jumped (a long stall, lost messages): follow it.
            self.counters["seq_resync"] += 1
            stream.consumed_seq = max(stream.consumed_seq, header.seq - 1)
        stream.far_ahead = 0
        self._arrivals += 1
        stream.received[header.seq] = (self._arrivals, msg)
        stream.max_seq = max(stream.max_seq, header.seq)
        keep = state.spec.keep_last
        if keep is not None and len(stream.received) > keep:
            # Superseded by newer ones: what a keep-last input is for, not a loss.
            for seq in sorted(stream.received)[: len(stream.received) - keep]:
                del stream.received[seq]
        if header.publisher not in state.announced and self._lockstep_gated(state.spec.producer):
            self.counters["unannounced_dropped"] += state.trim_unannounced()
        self._changed.set()

    async def _pump_input(self, sub: Subscription, state: _InputState) -> None:
        async for sample in sub:
            try:
                msg = self._decode(sample, state.spec.types)
                if msg is None:
                    continue
                header = getattr(msg, "header", None)
                if not isinstance(header, Header):
                    self.counters["malformed"] += 1
                    continue
                if not self._foreign(header):
                    self._accept(state, header, msg)
            except Exception:
                # Whatever one message does, the input keeps flowing.
                self.counters["input_errors"] += 1
                log.exception("%s: failed on a message on %s", self.service.name, sample.key)

    def _before_first_tick(self) -> bool:
        """A lockstep participant that has not handled a tick yet (it may be joining)."""
        return self._lockstep and not self.is_master and self._handled_tick < 0

    def _note_watermark(
        self,
        producer: str,
        tick: int,
        publisher: str,
        published: dict[str, int],
        since: dict[str, int] | None = None,
    ) -> bool:
        """Keep a producer's watermark if it is one we gate on and near our tick."""
        if producer not in self._watched:
            self.counters["ignored_watermarks"] += 1
            return False
        lockstep = self._lockstep
        joining = self._before_first_tick()
        if lockstep and not joining and tick > self._handled_tick + TICK_WINDOW:
            self.counters["seq_ahead"] += 1
            return False
        per_tick = self._watermarks.setdefault(producer, {})
        per_tick[tick] = (publisher, dict(published), dict(since or {}))
        # Handled ticks are forgotten; ahead, the window above bounds what is kept (a
        # replay may announce every tick at once).
        horizon = min(tick, self._handled_tick) - 4
        if joining:
            horizon = max(per_tick) - TICK_WINDOW
        for old in [t for t in per_tick if t < horizon]:
            del per_tick[old]
        for key, seq in published.items():
            state = self._inputs.get(key)
            if state is not None and state.spec.producer == producer:
                if publisher not in state.announced and len(state.announced) >= MAX_PUBLISHERS:
                    state.announced.pop(next(iter(state.announced)))
                state.announced[publisher] = max(state.announced.get(publisher, -1), seq)
        return True

    async def _pump_watermarks(self, sub: Subscription) -> None:
        async for sample in sub:
            try:
                msg = self._decode(sample, Watermark)
                if not isinstance(msg, Watermark) or msg.service == self.service.name:
                    continue
                if self._foreign(msg.header):
                    continue
                if self._note_watermark(
                    msg.service, msg.tick, msg.header.publisher, msg.published, msg.since
                ):
                    self._changed.set()
            except Exception:
                self.counters["input_errors"] += 1
                log.exception("%s: failed on a watermark", self.service.name)

    async def _pump_clock(self, sub: Subscription) -> None:
        async for sample in sub:
            try:
                msg = self._decode(sample, ClockTick)
                if not isinstance(msg, ClockTick) or self._foreign(msg.header):
                    continue
                if msg.tick <= self._handled_tick or (
                    msg.tick in self._ticks and self._handled_tick >= 0
                ):
                    # The master re-sent a tick (one we handled, or the one we wait on):
                    # someone lacks our outputs (lost, or a joiner's).
                    self.counters["resend_requests"] += 1
                    await self._resend()
                    if msg.tick <= self._handled_tick:
                        continue
                if not self._lockstep and (
                    self._clock_ref is None or msg.header.stamp_s > self._clock_ref[0]
                ):
                    self._clock_ref = (msg.header.stamp_s, time.monotonic())
                if self._file_tick(msg):
                    self._changed.set()
            except Exception:
                self.counters["input_errors"] += 1
                log.exception("%s: failed on a clock tick", self.service.name)

    def _file_tick(self, msg: ClockTick) -> bool:
        """Keep a clock tick to handle (it doubles as the master's watermark); bounded to
        TICK_WINDOW ticks, before the first tick too."""
        if not self._note_watermark(
            CLOCK_MASTER, msg.tick, msg.header.publisher, msg.published, msg.since
        ):
            return False
        self._ticks[msg.tick] = msg
        if len(self._ticks) > TICK_WINDOW + 1:
            del self._ticks[min(self._ticks)]
        return True

    # --------------------------------------------------------------- gating
    def _announced(
        self, producer: str, tick: int
    ) -> tuple[str, dict[str, int], dict[str, int]] | None:
        return self._watermarks.get(producer, {}).get(tick)

    def _adopt_join_point(self, state: _InputState, tick: int) -> bool:
        """Joining at ``tick``: the input's stream starts after what its producer had
        published before the tick; held messages of the tick are filed. False while the
        producer's watermark for the tick is missing."""
        announced = self._announced(state.spec.producer, tick)
        if announced is None:
            return False
        publisher, published, since = announced
        key = state.spec.key
        stream = state.stream(publisher)
        first = since.get(key, -1)
        upto = published.get(key, -1)
        if stream.consumed_seq < first:
            stream.consumed_seq = first
            for seq in [s for s in stream.received if s <= first]:
                del stream.received[seq]
        for pub, seq, msg in state.join_pending:
            if pub == publisher and first < seq <= upto and seq not in stream.received:
                self._arrivals += 1
                stream.received[seq] = (self._arrivals, msg)
                stream.max_seq = max(stream.max_seq, seq)
        state.join_pending = [p for p in state.join_pending if p[0] != publisher]
        return True

    @staticmethod
    def _holds(stream: _Stream | None, upto: int, keep_last: bool) -> bool:
        """Whether ``stream`` holds what a watermark announcing ``upto`` requires: every
        message up to it (a keep-last input: it or a newer one). Sequence numbers past
        ``upto`` do not count, so a forged future message makes nothing ready early."""
        if stream is None:
            return upto < 0
        if upto <= stream.consumed_seq:
            return True
        if keep_last:
            return any(seq >= upto for seq in stream.received)
        missing = upto - stream.consumed_seq
        if len(stream.received) < missing:
            return False
        return all(seq in stream.received for seq in range(stream.consumed_seq + 1, upto + 1))

    def _gated(self, producer: str) -> bool:
        """Inputs of services outside the lockstep set are taken as they come."""
        return producer in self._gated_producers

    def _inputs_ready(self, tick: int) -> bool:
        for state in self._inputs.values():
            wanted_tick = tick - state.spec.lag
            if wanted_tick < 0 or not self._gated(state.spec.producer):
                continue
            if tick == self.joined_at and not self._adopt_join_point(state, wanted_tick):
                return False
            announced = self._announced(state.spec.producer, wanted_tick)
            if announced is None:
                return False
            publisher, published, _ = announced
            if not self._holds(
                state.streams.get(publisher),
                published.get(state.spec.key, -1),
                state.spec.keep_last is not None,
            ):
                return False
        return True

    def _participants_done(self, tick: int) -> bool:
        return all(self._announced(p, tick) is not None for p in self.participants)

    async def _wait_for(
        self,
        condition: str,
        predicate: Callable[[], bool],
        on_stall: Callable[[], Awaitable[None]] | None = None,
    ) -> None:
        """Wait until ``predicate()``; after ``resend_after_s`` of silence call ``on_stall``."""
        delay = self.resend_after_s
        deadline = time.monotonic() + self.settings.clock.watermark_timeout_s
        while not predicate():
            self._changed.clear()
            if predicate():
                break
            try:
                async with asyncio.timeout(delay):
                    await self._changed.wait()
            except TimeoutError:
                if time.monotonic() > deadline:
                    raise TimeoutError(
                        f"{self.service.name}: gave up waiting for {condition}"
                    ) from None
                self.counters["stalls"] += 1
                if on_stall is not None:
                    await on_stall()
                delay = min(delay * 2, 5.0)

    def _master_may_start(self, tick: int) -> bool:
        return (self._participants_done(tick - 1) and self._inputs_ready(tick)) or (
            self._stop.is_set()
        )

    def _participant_may_start(self, tick: int) -> bool:
        return (tick in self._ticks and self._inputs_ready(tick)) or self._stop.is_set()

    def _take_inbox(self, tick: int) -> dict[str, list[Message]]:
        inbox: dict[str, list[Message]] = {}
        for key, state in self._inputs.items():
            wanted_tick = tick - state.spec.lag
            if not self._lockstep_gated(state.spec.producer):
                # Everything that arrived, from every publisher, in arrival order.
                taken: list[tuple[int, Message]] = []
                for each in state.streams.values():
                    taken.extend(each.received.values())
                    each.consumed_seq = max(each.consumed_seq, each.max_seq)
                    each.received.clear()
                taken.sort(key=lambda item: item[0])
                keep = state.spec.keep_last
                inbox[key] = [m for _, m in (taken[-keep:] if keep is not None else taken)]
                continue
            announced = self._announced(state.spec.producer, wanted_tick)
            if wanted_tick < 0 or announced is None:
                inbox[key] = []
                continue
            publisher, published, _ = announced
            stream = state.streams.get(publisher)
            upto = published.get(key, -1)
            if stream is None:
                inbox[key] = []
                continue
            seqs = sorted(s for s in stream.received if stream.consumed_seq < s <= upto)
            inbox[key] = [stream.received.pop(s)[1] for s in seqs]
            stream.consumed_seq = max(stream.consumed_seq, upto)
            # What lies at or below the consumed count is stale (superseded keep-last).
            for s in [s for s in stream.received if s <= stream.consumed_seq]:
                del stream.received[s]
        return inbox

    # -------------------------------------------------------------- outputs
    async def _send(self, key: str, payload: bytes, message: Message | None = None) -> None:
        if message is not None and self._publish_message is not None:
            await self._publish_message(key, payload, message, large=_is_large(key))
        else:
            await self.bus.publish(key, payload, large=_is_large(key))

    async def _flush(self, ctx: TickContext) -> None:
        outbox: list[tuple[str, bytes]] = []
        for key, msg in ctx.outbox:
            payload = codec.encode(msg)
            header = getattr(msg, "header", None)
            if isinstance(header, Header):
                self._published[key] = max(self._published.get(key, -1), header.seq)
            outbox.append((key, payload))
            await self._send(key, payload, msg)
        self._last_outbox = outbox

    async def _resend(self) -> None:
        for key, payload in self._last_outbox:
            await self._send(key, payload)
        if self._last_tick_msg is not None:
            await self._send(
                keys.clock(self.robot)
                if self.is_master
                else keys.watermark(self.robot, self.service.name),
                self._last_tick_msg,
            )

    def _header(self, key: str, stamp_s: float, tick: int) -> Header:
        seq = self._next_seq.get(key, 0)
        self._next_seq[key] = seq + 1
        return Header(
            robot_id=self.robot,
            stamp_s=stamp_s,
            seq=seq,
            tick=tick,
            episode=self.episode,
            publisher=self.publisher,
        )

    async def _publish_watermark(self, tick: int, stamp_s: float, since: dict[str, int]) -> None:
        key = keys.watermark(self.robot, self.service.name)
        msg = Watermark(
            header=self._header(key, stamp_s, tick),
            service=self.service.name,
            tick=tick,
            published=dict(self._published),
            since=since,
        )
        self._last_tick_msg = codec.encode(msg)
        await self._send(key, self._last_tick_msg, msg)

    async def _publish_health(
        self, stamp_s: float, tick: int, status: HealthStatus | None = None
    ) -> None:
        key = keys.health(self.robot, self.service.name)
        own_status, detail = self.service.health_detail()
        msg = Health(
            header=self._header(key, stamp_s, tick),
            service=self.service.name,
            status=status or own_status,
            detail=detail,
            counters=dict(self.counters),
        )
        await self._send(key, codec.encode(msg), msg)

    async def _run_tick(self, tick: int, stamp_s: float, dt_s: float) -> TickContext:
        period = max(1, self.service.period_ticks)
        due = tick % period == 0
        # Inputs accumulate until the service runs: a 2 Hz planner sees every grid delta.
        ctx = TickContext(
            robot_id=self.robot,
            tick=tick,
            stamp_s=stamp_s,
            dt_s=dt_s,
            inbox=self._take_inbox(tick) if due else {},
            counters=self.counters,
            _next_seq=self._next_seq,
            episode=self.episode,
            publisher=self.publisher,
        )
        if due:
            try:
                await self.service.on_tick(ctx)
            except Exception:
                # A bug in one tick degrades the service; it does not stop the episode.
                self.counters["tick_errors"] += 1
                log.exception("%s: on_tick failed at tick %d", self.service.name, tick)
        await self._flush(ctx)
        return ctx

    # ----------------------------------------------------------------- modes
    async def run(self) -> RunResult:
        """Run until the clock's final tick (or :meth:`stop`); always closes cleanly."""
        await self._start()
        try:
            if self.settings.clock.mode == "realtime":
                return await self._run_realtime()
            if self.is_master:
                return await self._run_master()
            return await self._run_participant()
        finally:
            with contextlib.suppress(Exception):
                await self._publish_health(time.time(), self._handled_tick, "stopped")
            await self._close()

    def stop(self) -> None:
        self._stop.set()
        self._changed.set()

    async def _wait_participants_alive(self) -> None:
        watch = await self.bus.watch_liveliness(keys.all_liveliness(self.robot))
        alive: set[str] = set()
        wanted = set(self.participants)
        prefix = keys.liveliness(self.robot, "")
        try:
            async with asyncio.timeout(self.settings.clock.watermark_timeout_s):
                while not wanted <= alive:
                    event = await watch.__anext__()
                    name = event.key[len(prefix) :]
                    if event.alive:
                        alive.add(name)
                    else:
                        alive.discard(name)
        except TimeoutError:
            raise TimeoutError(
                f"sim_bridge: participants never came up: {sorted(wanted - alive)}"
            ) from None
        finally:
            await watch.close()

    async def _run_master(self) -> RunResult:
        dt_s = self.settings.clock.dt_s
        await self._wait_participants_alive()
        tick = 0
        final = False
        while True:
            stamp_s = round(tick * dt_s, 9)
            if tick > 0:
                previous = tick - 1
                await self._wait_for(
                    f"watermarks of tick {previous}",
                    functools.partial(self._master_may_start, previous + 1),
                    self._resend,
                )
            if self._stop.is_set():
                final = True
            since = dict(self._published)
            ctx = await self._run_tick(tick, stamp_s, dt_s)
            final = final or ctx.final
            key = keys.clock(self.robot)
            msg = ClockTick(
                header=self._header(key, stamp_s, tick),
                tick=tick,
                dt_s=dt_s,
                published=dict(self._published),
                since=since,
                final=final,
            )
            self._last_tick_msg = codec.encode(msg)
            await self._send(key, self._last_tick_msg, msg)
            self._handled_tick = tick
            if tick % 10 == 0:
                await self._publish_health(stamp_s, tick)
            if final:
                # Let every participant handle the final tick before the master leaves.
                last = tick
                await self._wait_for(
                    "final watermarks",
                    functools.partial(self._participants_done, last),
                    self._resend,
                )
                return RunResult(self.service.name, tick + 1, self.counters, True)
            tick += 1

    async def _run_participant(self) -> RunResult:
        await self._wait_for("the first tick", lambda: bool(self._ticks) or self._stop.is_set())
        tick = min(self._ticks, default=0)
        if tick > 0:
            self.joined_at = tick
            self.counters["joined_mid_episode"] += 1
            log.info("%s: joining the running episode at tick %d", self.service.name, tick)
        ticks = 0
        while True:
            current = tick
            await self._wait_for(
                f"tick {current}",
                functools.partial(self._participant_may_start, current),
            )
            if self._stop.is_set():
                return RunResult(self.service.name, ticks, self.counters, False)
            clock = self._ticks.pop(tick)
            since = dict(self._published)
            ctx = await self._run_tick(tick, clock.header.stamp_s, clock.dt_s)
            ticks += 1
            self._handled_tick = tick
            if tick == self.joined_at:
                for state in self._inputs.values():
                    state.join_pending.clear()
            await self._publish_watermark(tick, clock.header.stamp_s, since)
            if tick % 10 == 0:
                await self._publish_health(clock.header.stamp_s, tick)
            if clock.final or ctx.final:
                return RunResult(self.service.name, ticks, self.counters, True)
            tick += 1

    async def _run_realtime(self) -> RunResult:
        clock = self.settings.clock
        period_s = max(1, self.service.period_ticks) * clock.dt_s / clock.realtime_rate
        if not self.is_master:
            # Nothing to do before the robot's clock runs; then its time base.
            while self._clock_ref is None and not self._stop.is_set():
                self._changed.clear()
                if self._clock_ref is None:
                    await self._changed.wait()
        start = time.monotonic()
        last = start
        tick = 0
        stamp_s = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            dt_s = (now - last) * clock.realtime_rate
            last = now
            if self._clock_ref is None:
                stamp_s = (now - start) * clock.realtime_rate
            else:
                ref_s, ref_wall = self._clock_ref
                stamp_s = max(stamp_s, ref_s + (now - ref_wall) * clock.realtime_rate)
            # In real time ``tick`` counts this service's own cycles.
            ctx = await self._run_tick(
                tick * max(1, self.service.period_ticks), stamp_s, dt_s if tick else 0.0
            )
            if self.is_master:
                key = keys.clock(self.robot)
                msg = ClockTick(
                    header=self._header(key, stamp_s, tick),
                    tick=tick,
                    dt_s=clock.dt_s,
                    published=dict(self._published),
                    final=ctx.final,
                )
                await self._send(key, codec.encode(msg))
                if ctx.final:
                    return RunResult(self.service.name, tick + 1, self.counters, True)
            elif any(t.final for t in self._ticks.values()):
                return RunResult(self.service.name, tick + 1, self.counters, True)
            self._ticks.clear()
            if tick % max(1, round(1.0 / period_s)) == 0:
                await self._publish_health(stamp_s, tick)
            tick += 1
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(
                    self._stop.wait(), max(0.0, period_s - (time.monotonic() - now))
                )
        return RunResult(self.service.name, tick, self.counters, False)
