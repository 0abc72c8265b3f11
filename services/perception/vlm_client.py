"""One client for OpenAI-compatible VLM servers (vLLM, SGLang, llama.cpp, Ollama, the stub).

It asks the two questions of paper §IV-A (:mod:`services.perception.vlm_protocol`) over
``httpx.AsyncClient`` and never raises into the mission: a frame whose answer cannot be
had or read is dropped and counted, and perception carries on with what it knows.

- **timeouts**: connect and read timeouts per request, and a deadline per question
  including retries (below the lockstep watermark timeout);
- **retries**: connection errors, timeouts, 408, 429 and 5xx are retried ``retries``
  times with exponential backoff ``backoff_base_s * 2**i``; other 4xx are not (the
  request itself is wrong), nor are malformed answers (temperature 0 repeats them);
- **bounded answers**: a body beyond ``max_answer_bytes`` is refused while it is read
  (never held whole), and an answer that cannot be decoded (bad gzip, JSON nested too
  deep) is malformed like any other;
- **concurrency**: at most ``concurrency`` requests in flight;
- **circuit breaker**: after ``breaker_failures`` consecutive failed questions the
  breaker opens and questions fail at once for ``breaker_reset_s``; then one trial
  question goes through (half-open) and its outcome closes or re-opens the breaker.
  The clock is injectable: in lockstep the node passes simulation time, so a run with a
  failing server is still reproducible; in real time it is wall time;
- **outages**: a spell from the first of the failures that opened the breaker to the
  next answered question is an outage; the breaker keeps them (start and end [s of the
  client's clock]) and the service reports their number and length in its health
  (``vlm_outages``, ``vlm_outage_ms``, ``vlm_outage_longest_ms``, ``vlm_down``), so the
  run's summary can say that the VLM was down, for how long, and whether it came back.
"""

from __future__ import annotations

import asyncio
import json
import logging
import time
from collections import Counter
from collections.abc import Awaitable, Callable
from typing import Any, Literal

import httpx

from common.scene.detections import FrameAnalysis
from common.scene.params import VlmParams
from services.perception.vlm_protocol import (
    MalformedAnswer,
    keyframe_request,
    message_content,
    read_keyframe_answer,
    read_related_answer,
    related_request,
)

log = logging.getLogger(__name__)

BreakerState = Literal["closed", "open", "half_open"]


class CircuitBreaker:
    """Consecutive-failure breaker with a half-open trial (see the module docstring)."""

    def __init__(self, failures: int, reset_s: float) -> None:
        self.failures_to_open = failures
        self.reset_s = reset_s
        self.state: BreakerState = "closed"
        self.consecutive_failures = 0
        self.opened_at_s = 0.0
        self.times_opened = 0
        self._trial_in_flight = False
        #: When the current run of consecutive failures began [s], None after a success.
        self.failing_since_s: float | None = None
        #: Outages that have ended: (start, end) [s of the client's clock].
        self.outages: list[tuple[float, float]] = []

    def allow(self, now_s: float) -> bool:
        """Whether a call may go out now (a half-open breaker lets one through)."""
        if self.state == "closed":
            return True
        if self.state == "open" and now_s - self.opened_at_s >= self.reset_s:
            self.state = "half_open"
        if self.state == "half_open" and not self._trial_in_flight:
            self._trial_in_flight = True
            return True
        return False

    def abandon(self) -> None:
        """A call that was let through ended without an outcome (cancelled)."""
        self._trial_in_flight = False

    def success(self, now_s: float) -> None:
        if self.times_opened and self.state != "closed" and self.failing_since_s is not None:
            self.outages.append((self.failing_since_s, now_s))
        self.state = "closed"
        self.consecutive_failures = 0
        self.failing_since_s = None
        self._trial_in_flight = False

    def failure(self, now_s: float) -> None:
        self.consecutive_failures += 1
        self._trial_in_flight = False
        if self.failing_since_s is None:
            self.failing_since_s = now_s
        if self.state == "half_open" or self.consecutive_failures >= self.failures_to_open:
            if self.state != "open":
                self.times_opened += 1
            self.state = "open"
            self.opened_at_s = now_s

    def down_since_s(self) -> float | None:
        """When the outage going on now began [s] (None: the breaker is closed)."""
        return self.failing_since_s if self.state != "closed" else None

    def outage_counters(self, now_s: float) -> dict[str, int]:
        """Outages so far, the one going on included (up to ``now_s``): their number,
        total and longest length [ms], and whether one is going on (1) or not (0)."""
        spells = [end - start for start, end in self.outages]
        down = self.down_since_s()
        if down is not None:
            spells.append(now_s - down)
        return {
            "vlm_outages": len(spells),
            "vlm_outage_ms": round(1000 * sum(spells)),
            "vlm_outage_longest_ms": round(1000 * max(spells, default=0.0)),
            "vlm_down": int(down is not None),
        }


class VlmUnavailable(RuntimeError):
    """A question could not be answered; the message is the reason."""


_RETRY_STATUS = frozenset({408, 425, 429, 500, 502, 503, 504})


class VlmClient:
    """Asks a VLM server the keyframe and L_rel questions (see the module docstring).

    ``counters`` holds ``frames_sent``, ``frames_dropped``, ``vlm_errors`` and finer
    reasons (``timeouts``, ``http_<status>``, ``malformed``, ``repaired``, ``retries``,
    ``breaker_rejected``, ``items_dropped``, ``related_failed``).
    """

    def __init__(
        self,
        params: VlmParams,
        *,
        transport: httpx.AsyncBaseTransport | None = None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], Awaitable[None]] = asyncio.sleep,
    ) -> None:
        self.params = params
        self.clock = clock
        self._sleep = sleep
        key = params.api_key.get_secret_value() if params.api_key is not None else ""
        headers = {"Authorization": f"Bearer {key}"} if key else {}
        self._http = httpx.AsyncClient(
            base_url=params.url.rstrip("/"),
            headers=headers,
            timeout=httpx.Timeout(params.timeout_s, connect=params.connect_timeout_s),
            transport=transport,
        )
        self._limit = asyncio.Semaphore(params.concurrency)
        self.breaker = CircuitBreaker(params.breaker_failures, params.breaker_reset_s)
        self.counters: Counter[str] = Counter()
        self.last_error = ""
        #: The assistant text of the last answer received (for diagnostics).
        self.last_content = ""
        self._related: dict[str, tuple[str, ...]] = {}
        self._model: str | None = params.model or None

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> VlmClient:
        return self

    async def __aexit__(self, *_: object) -> None:
        await self.aclose()

    # -- the two questions -------------------------------------------------------------
    async def analyze_frame(
        self, image: bytes, width_px: int, height_px: int, media_type: str = "image/png"
    ) -> FrameAnalysis | None:
        """Room type and detections of one keyframe; ``None`` when the frame is dropped."""
        self.counters["frames_sent"] += 1
        try:
            content = await self._ask(keyframe_request(self.params, image, media_type))
            reading = read_keyframe_answer(content, self.params, width_px, height_px)
        except (MalformedAnswer, RecursionError) as exc:
            self._malformed(str(exc) or type(exc).__name__)
            self.counters["frames_dropped"] += 1
            return None
        except VlmUnavailable:
            self.counters["frames_dropped"] += 1
            return None
        self.breaker.success(self.clock())
        if reading.repairs:
            self.counters["repaired"] += 1
            log.info("repaired a keyframe answer: %s", ", ".join(reading.repairs))
        if reading.dropped:
            self.counters["items_dropped"] += len(reading.dropped)
            log.info(
                "dropped %d answer items: %s", len(reading.dropped), "; ".join(reading.dropped[:3])
            )
        return reading.analysis

    async def related_categories(self, category: str) -> tuple[str, ...] | None:
        """L_rel of ``category``, cached; ``None`` when it could not be had (not cached)."""
        if category in self._related:
            return self._related[category]
        try:
            content = await self._ask(related_request(self.params, category))
            related, repairs = read_related_answer(content, self.params.max_related)
        except (MalformedAnswer, RecursionError) as exc:
            self._malformed(str(exc) or type(exc).__name__)
            self.counters["related_failed"] += 1
            return None
        except VlmUnavailable:
            self.counters["related_failed"] += 1
            return None
        self.breaker.success(self.clock())
        if repairs:
            self.counters["repaired"] += 1
        self._related[category] = related
        return related

    async def list_models(self) -> list[str]:
        """Model ids from ``GET /models`` (raises :class:`VlmUnavailable`)."""
        try:
            response = await self._http.get("/models")
            response.raise_for_status()
            data = response.json().get("data", [])
            return [str(m.get("id")) for m in data if isinstance(m, dict)]
        except (httpx.HTTPError, ValueError, AttributeError) as exc:
            raise VlmUnavailable(f"GET /models failed: {exc}") from exc

    async def _server_model(self) -> str:
        """The model the server lists first (asked once), ``"default"`` if it lists none."""
        if self._model is None:
            try:
                models = await asyncio.wait_for(self.list_models(), self.params.timeout_s)
            except (VlmUnavailable, TimeoutError) as exc:
                log.warning("cannot list the server's models (%s); requesting 'default'", exc)
                return "default"
            self._model = models[0] if models else "default"
            log.info("VLM model: %s", self._model)
        return self._model

    def health(self) -> tuple[str, str]:
        """("ok" | "degraded", detail) for the service's health message."""
        if self.breaker.state != "closed":
            return "degraded", f"VLM breaker {self.breaker.state}: {self.last_error}"
        if self.breaker.consecutive_failures > 0:
            return "degraded", f"VLM failing: {self.last_error}"
        return "ok", ""

    # -- transport -----------------------------------------------------------------------
    def _malformed(self, reason: str) -> None:
        self.counters["malformed"] += 1
        self.counters["vlm_errors"] += 1
        self.last_error = f"malformed answer: {reason}"
        self.breaker.failure(self.clock())
        log.warning("rejected a VLM answer: %s", reason)

    async def _ask(self, body: dict[str, Any]) -> str:
        """The assistant text for ``body``; failures counted, breaker updated, raises
        :class:`VlmUnavailable`. Malformed answers are the caller's to report."""
        if not self.breaker.allow(self.clock()):
            self.counters["breaker_rejected"] += 1
            raise VlmUnavailable("circuit breaker open")
        try:
            if not body.get("model"):
                body = {**body, "model": await self._server_model()}
            async with self._limit:
                response = await asyncio.wait_for(
                    self._post_with_retries(body), self.params.frame_deadline_s
                )
        except (VlmUnavailable, TimeoutError) as exc:
            reason = str(exc) or "deadline exceeded"
            if isinstance(exc, TimeoutError):
                self.counters["timeouts"] += 1
            self.counters["vlm_errors"] += 1
            self.last_error = reason
            self.breaker.failure(self.clock())
            log.warning("VLM request failed: %s", reason)
            raise VlmUnavailable(reason) from exc
        except asyncio.CancelledError:
            self.breaker.abandon()
            raise
        content = message_content(response)
        self.last_content = content
        # The breaker hears of success only once the caller could read the answer: a
        # server that answers promptly with nonsense is failing too.
        return content

    async def _post_with_retries(self, body: dict[str, Any]) -> Any:
        reason = ""
        for attempt in range(self.params.retries + 1):
            if attempt:
                self.counters["retries"] += 1
                await self._sleep(self.params.backoff_base_s * 2 ** (attempt - 1))
            try:
                status, text = await self._post_bounded(body)
            except httpx.TimeoutException as exc:
                self.counters["timeouts"] += 1
                reason = f"timeout ({type(exc).__name__})"
                continue
            except httpx.TransportError as exc:
                self.counters["connection_errors"] += 1
                reason = f"connection error: {exc}"
                continue
            if status in _RETRY_STATUS:
                self.counters[f"http_{status}"] += 1
                reason = f"HTTP {status}: {text[:200]}"
                continue
            if status >= 400:
                self.counters[f"http_{status}"] += 1
                raise VlmUnavailable(f"HTTP {status}: {text[:200]}")
            try:
                return json.loads(text)
            except (ValueError, RecursionError) as exc:
                raise MalformedAnswer(f"response body is not JSON: {text[:80]!r}") from exc
        raise VlmUnavailable(f"{reason} after {self.params.retries + 1} attempts")

    async def _post_bounded(self, body: dict[str, Any]) -> tuple[int, str]:
        """POST ``body``; the status and the decoded body text, read up to
        ``max_answer_bytes`` (beyond: :class:`MalformedAnswer`, the rest unread)."""
        limit = self.params.max_answer_bytes
        async with self._http.stream("POST", "/chat/completions", json=body) as response:
            chunks: list[bytes] = []
            size = 0
            try:
                async for chunk in response.aiter_bytes():
                    size += len(chunk)
                    if size > limit:
                        raise MalformedAnswer(f"answer larger than {limit} bytes")
                    chunks.append(chunk)
            except httpx.DecodingError as exc:
                raise MalformedAnswer(f"undecodable answer body: {exc}") from exc
            return response.status_code, b"".join(chunks).decode("utf-8", errors="replace")
