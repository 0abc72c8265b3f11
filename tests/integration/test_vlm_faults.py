"""A VLM that misbehaves in every way the client guards against, within one episode
(timeouts, 5xx, malformed JSON, refused connections, each answer delayed 20 ms): perception is
degraded, the mission is still accomplished, as it is without faults."""

from __future__ import annotations

import asyncio
import json
from collections import Counter

import httpx
import pytest

from bench.episode import run_in_process

pytestmark = pytest.mark.slow


class FaultyVlm(httpx.AsyncBaseTransport):
    """Between perception and the stub: of every 10 chat requests, one times out, one
    answers 503, one answers 200 with a body that is not JSON, one is refused; every one
    is delayed by INJECTED_LATENCY_S (the in-process stub answers at once). Deterministic
    by request count, so the run is reproducible whatever the machine's speed."""

    INJECTED_LATENCY_S = 0.02

    def __init__(self, inner: httpx.AsyncBaseTransport) -> None:
        self.inner = inner
        self.requests = 0
        self.injected: Counter[str] = Counter()

    async def handle_async_request(self, request: httpx.Request) -> httpx.Response:
        if not request.url.path.endswith("/chat/completions"):
            return await self.inner.handle_async_request(request)
        self.requests += 1
        await asyncio.sleep(self.INJECTED_LATENCY_S)  # the latency being injected
        fault = self.requests % 10
        if fault == 1:
            self.injected["timeout"] += 1
            raise httpx.ReadTimeout("injected", request=request)
        if fault == 4:
            self.injected["503"] += 1
            return httpx.Response(503, json={"error": {"message": "overloaded"}})
        if fault == 6:
            self.injected["malformed"] += 1
            return httpx.Response(200, content=b'{"choices": [{"message": ')
        if fault == 8:
            self.injected["refused"] += 1
            raise httpx.ConnectError("injected: connection refused", request=request)
        return await self.inner.handle_async_request(request)


def test_a_faulty_vlm_degrades_perception_and_the_mission_is_still_accomplished() -> None:
    # Without faults this episode (seed 3, the default mission) is accomplished:
    # test_bring_up.test_default_mission_is_accomplished_by_separate_processes.
    transports: list[FaultyVlm] = []

    def wrap(inner: httpx.AsyncBaseTransport) -> httpx.AsyncBaseTransport:
        transports.append(FaultyVlm(inner))
        return transports[-1]

    faulty = run_in_process(seed=3, wrap_vlm_transport=wrap)
    s = faulty.summary
    assert s is not None and s.outcome == "accepted" and s.gt_satisfied, s
    (vlm,) = transports
    assert set(vlm.injected) == {"timeout", "503", "malformed", "refused"}, vlm.injected
    counters = faulty.results["perception"].counters
    # Each transient fault was retried once and the retry answered; each malformed
    # answer dropped its frame (not retried: temperature 0 repeats it).
    assert counters["retries"] == vlm.injected.total() - vlm.injected["malformed"], counters
    assert counters["malformed"] == counters["vlm_errors"] == vlm.injected["malformed"], counters
    print(
        "faults injected:", dict(vlm.injected), "of", vlm.requests, "requests;",
        json.dumps({k: counters[k] for k in ("retries", "malformed", "vlm_errors")}),
    )  # fmt: skip
