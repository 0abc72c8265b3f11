"""The VLM client: against the stub over HTTP, and failure injection with MockTransport."""

from __future__ import annotations

import asyncio
import json
import logging
from collections.abc import Callable
from typing import Any

import httpx
import pytest

from common.scene.params import VlmParams, VlmStubParams
from common.scene.synthetic import example_truth, synthetic_png
from services.perception.vlm_client import CircuitBreaker, VlmClient
from services.vlm_stub import server

GOOD = {
    "room_type": "kitchen",
    "objects": [{"label": "fridge", "bbox_2d": [100, 100, 400, 900], "confidence": 0.9}],
}


def _completion(content: str) -> dict[str, Any]:
    return {
        "id": "x",
        "object": "chat.completion",
        "choices": [
            {
                "index": 0,
                "message": {"role": "assistant", "content": content},
                "finish_reason": "stop",
            }
        ],
    }


class FakeTime:
    """A clock and a sleep that advances it, so backoff costs no wall time."""

    def __init__(self) -> None:
        self.now_s = 0.0
        self.slept: list[float] = []

    def clock(self) -> float:
        return self.now_s

    async def sleep(self, seconds: float) -> None:
        self.slept.append(seconds)
        self.now_s += seconds


def _client(
    handler: Callable[[httpx.Request], Any], time: FakeTime | None = None, **overrides: Any
) -> VlmClient:
    time = time or FakeTime()
    overrides.setdefault("model", "m")
    params = VlmParams(url="http://vlm.test/v1", **overrides)
    return VlmClient(
        params, transport=httpx.MockTransport(handler), clock=time.clock, sleep=time.sleep
    )


async def test_against_the_stub_server() -> None:
    stub = await server.start(
        VlmStubParams(
            port=0,
            p_detect_near=1.0,
            detect_scale_m=1e6,
            occlusion_exponent=0.0,
            false_positive_rate=0.0,
        )
    )
    try:
        async with VlmClient(VlmParams(url=stub.url)) as client:
            analysis = await client.analyze_frame(synthetic_png(example_truth()), 320, 240)
            related = await client.related_categories("fridge")
            again = await client.related_categories("fridge")
            models = await client.list_models()
    finally:
        await stub.stop()
    assert analysis is not None
    assert len(analysis.detections) == 3
    sofa = min(analysis.detections, key=lambda d: d.box_px[0])
    assert sofa.box_px[0] == pytest.approx(30, abs=12)
    assert related is not None and related[0] == "kitchen"
    assert again is related
    assert models == ["qwen-vl-stub"]
    assert client.counters["frames_sent"] == 1
    assert client.counters["frames_dropped"] == 0
    assert client.health() == ("ok", "")


async def test_pixel_mode_against_the_stub() -> None:
    stub = await server.start(
        VlmStubParams(
            port=0,
            box_mode="pixels",
            p_detect_near=1.0,
            detect_scale_m=1e6,
            occlusion_exponent=0.0,
            false_positive_rate=0.0,
            box_jitter_frac=0.0,
        )
    )
    try:
        async with VlmClient(VlmParams(url=stub.url, box_mode="pixels")) as client:
            analysis = await client.analyze_frame(synthetic_png(example_truth()), 320, 240)
    finally:
        await stub.stop()
    assert analysis is not None
    sofa = min(analysis.detections, key=lambda d: d.box_px[0])
    for got, want in zip(sofa.box_px, (30, 110, 150, 220), strict=True):
        assert got == pytest.approx(want, abs=1.0)


async def test_model_defaults_to_the_servers_first() -> None:
    requested: list[str] = []

    def handler(request: httpx.Request) -> httpx.Response:
        if request.url.path.endswith("/models"):
            return httpx.Response(200, json={"object": "list", "data": [{"id": "Qwen/Qwen3-VL"}]})
        requested.append(json.loads(request.content)["model"])
        return httpx.Response(200, json=_completion(json.dumps(GOOD)))

    client = _client(handler, model="")
    await client.analyze_frame(b"png", 320, 240)
    await client.analyze_frame(b"png", 320, 240)
    assert requested == ["Qwen/Qwen3-VL", "Qwen/Qwen3-VL"]


async def test_api_key_sent_as_bearer() -> None:
    seen: list[str | None] = []

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append(request.headers.get("authorization"))
        return httpx.Response(200, json=_completion(json.dumps(GOOD)))

    client = _client(handler, api_key="secret")
    assert await client.analyze_frame(b"png", 320, 240) is not None
    assert seen == ["Bearer secret"]
    no_key = _client(handler)
    await no_key.analyze_frame(b"png", 320, 240)
    assert seen[-1] is None


async def test_timeouts_are_retried_with_backoff_then_succeed() -> None:
    calls = 0

    def handler(request: httpx.Request) -> httpx.Response:
        nonlocal calls
        calls += 1
        if calls <= 2:
            raise httpx.ReadTimeout("slow", request=request)
        return httpx.Response(200, json=_completion(json.dumps(GOOD)))

    time = FakeTime()
    client = _client(handler, time, retries=2, backoff_base_s=0.5)
    analysis = await client.analyze_frame(b"png", 320, 240)
    assert analysis is not None and analysis.detections[0].label == "fridge"
    assert calls == 3
    assert time.slept == [0.5, 1.0]
    assert client.counters["retries"] == 2
    assert client.counters["timeouts"] == 2
    assert client.counters["frames_dropped"] == 0


async def test_persistent_500_drops_the_frame_without_raising() -> None:
    calls = 0

    def handler(request: httpx.Request) -> httpx.Response:
        nonlocal calls
        calls += 1
        return httpx.Response(500, text="internal error")

    client = _client(handler, retries=2)
    assert await client.analyze_frame(b"png", 320, 240) is None
    assert calls == 3
    assert client.counters["frames_dropped"] == 1
    assert client.counters["vlm_errors"] == 1
    status, detail = client.health()
    assert status == "degraded" and "500" in detail


async def test_client_errors_are_not_retried() -> None:
    calls = 0

    def handler(request: httpx.Request) -> httpx.Response:
        nonlocal calls
        calls += 1
        return httpx.Response(400, json={"error": {"message": "bad schema"}})

    client = _client(handler, retries=3)
    assert await client.analyze_frame(b"png", 320, 240) is None
    assert calls == 1
    assert client.counters["http_400"] == 1


@pytest.mark.parametrize(
    "response",
    [
        httpx.Response(200, content=b"<html>gateway</html>"),
        httpx.Response(200, json={"unexpected": True}),
        httpx.Response(200, json=_completion("I cannot help with that.")),
        httpx.Response(200, json=_completion('{"room_type": "kitchen"}')),
    ],
)
async def test_garbage_is_rejected_and_counted(response: httpx.Response) -> None:
    client = _client(lambda request: response)
    assert await client.analyze_frame(b"png", 320, 240) is None
    assert client.counters["malformed"] == 1
    assert client.counters["frames_dropped"] == 1


async def test_fenced_answer_is_repaired_and_counted() -> None:
    content = "Here you go:\n```json\n" + json.dumps(GOOD) + "\n```"
    client = _client(lambda request: httpx.Response(200, json=_completion(content)))
    analysis = await client.analyze_frame(b"png", 320, 240)
    assert analysis is not None and len(analysis.detections) == 1
    assert client.counters["repaired"] == 1


async def test_breaker_opens_rejects_then_half_opens() -> None:
    calls = 0
    healthy = False

    def handler(request: httpx.Request) -> httpx.Response:
        nonlocal calls
        calls += 1
        if healthy:
            return httpx.Response(200, json=_completion(json.dumps(GOOD)))
        raise httpx.ConnectError("refused", request=request)

    time = FakeTime()
    client = _client(handler, time, retries=0, breaker_failures=3, breaker_reset_s=10.0)
    for _ in range(3):
        assert await client.analyze_frame(b"png", 320, 240) is None
    assert calls == 3 and client.breaker.state == "open"
    # open: no request goes out
    assert await client.analyze_frame(b"png", 320, 240) is None
    assert calls == 3 and client.counters["breaker_rejected"] == 1
    assert client.health()[0] == "degraded"
    # after the reset time one trial goes through; it fails, the breaker re-opens
    time.now_s += 10.0
    assert await client.analyze_frame(b"png", 320, 240) is None
    assert calls == 4 and client.breaker.state == "open"
    time.now_s += 10.0
    healthy = True
    assert await client.analyze_frame(b"png", 320, 240) is not None
    assert client.health() == ("ok", "")
    assert client.counters["frames_dropped"] == 5


def test_breaker_lets_one_trial_through_when_half_open() -> None:
    breaker = CircuitBreaker(failures=1, reset_s=5.0)
    breaker.failure(0.0)
    assert not breaker.allow(1.0)
    assert breaker.allow(5.0)
    assert not breaker.allow(5.0)  # the trial is in flight
    breaker.success(5.0)
    assert breaker.allow(5.1) and breaker.allow(5.1)


def test_an_outage_runs_from_the_first_failure_that_opened_the_breaker_to_the_next_answer() -> None:
    breaker = CircuitBreaker(failures=3, reset_s=5.0)
    breaker.failure(1.0)
    breaker.success(1.5)  # one failed question is no outage
    assert breaker.outage_counters(2.0)["vlm_outages"] == 0
    for t in (10.0, 11.0, 12.0):
        breaker.failure(t)
    assert breaker.state == "open" and breaker.down_since_s() == 10.0
    assert breaker.outage_counters(20.0) == {
        "vlm_outages": 1,
        "vlm_outage_ms": 10_000,
        "vlm_outage_longest_ms": 10_000,
        "vlm_down": 1,
    }
    assert breaker.allow(17.0)
    breaker.failure(17.0)  # the half-open trial fails: the same outage goes on
    assert breaker.allow(22.0)
    breaker.success(30.5)
    assert breaker.outage_counters(40.0) == {
        "vlm_outages": 1,
        "vlm_outage_ms": 20_500,
        "vlm_outage_longest_ms": 20_500,
        "vlm_down": 0,
    }
    for t in (50.0, 50.5, 51.0):
        breaker.failure(t)
    counters = breaker.outage_counters(52.0)
    assert counters["vlm_outages"] == 2 and counters["vlm_down"] == 1
    assert counters["vlm_outage_ms"] == 22_500 and counters["vlm_outage_longest_ms"] == 20_500


async def test_concurrency_is_bounded() -> None:
    in_flight = 0
    peak = 0

    async def handler(request: httpx.Request) -> httpx.Response:
        nonlocal in_flight, peak
        in_flight += 1
        peak = max(peak, in_flight)
        for _ in range(5):
            await asyncio.sleep(0)
        in_flight -= 1
        return httpx.Response(200, json=_completion(json.dumps(GOOD)))

    client = _client(handler, concurrency=2)
    results = await asyncio.gather(*(client.analyze_frame(b"png", 320, 240) for _ in range(6)))
    assert all(r is not None for r in results)
    assert peak == 2


async def test_deadline_bounds_a_hanging_server() -> None:
    release = asyncio.Event()

    async def handler(request: httpx.Request) -> httpx.Response:
        await release.wait()
        return httpx.Response(200, json=_completion(json.dumps(GOOD)))

    client = _client(handler, frame_deadline_s=0.05)
    assert await client.analyze_frame(b"png", 320, 240) is None
    assert client.counters["timeouts"] == 1
    release.set()


async def test_related_failure_is_not_cached() -> None:
    ok = False

    def handler(request: httpx.Request) -> httpx.Response:
        if not ok:
            return httpx.Response(503)
        return httpx.Response(200, json=_completion('{"related": ["kitchen"]}'))

    client = _client(handler, retries=0)
    assert await client.related_categories("fridge") is None
    ok = True
    assert await client.related_categories("fridge") == ("kitchen",)
    assert client.counters["related_failed"] == 1


async def test_an_oversized_answer_is_refused_unread() -> None:
    sent = 0

    async def body() -> Any:
        nonlocal sent
        chunk = b"x" * 65536
        for _ in range(1000):  # 64 MB if it were read whole
            sent += len(chunk)
            yield chunk

    client = _client(lambda request: httpx.Response(200, content=body()))
    assert await client.analyze_frame(b"png", 320, 240) is None
    assert client.counters["malformed"] == 1
    assert sent <= client.params.max_answer_bytes + 2 * 65536


@pytest.mark.parametrize(
    "response",
    [
        lambda: httpx.Response(200, content=b"[" * 100_000 + b"]" * 100_000),  # too deep
        lambda: httpx.Response(200, json=_completion("[" * 100_000 + "]" * 100_000)),
        lambda: httpx.Response(
            200, headers={"Content-Encoding": "gzip"}, stream=httpx.ByteStream(b"not gzip")
        ),
    ],
)
async def test_undecodable_answers_are_malformed_not_raised(
    response: Callable[[], httpx.Response],
) -> None:
    client = _client(lambda request: response())
    assert await client.analyze_frame(b"png", 320, 240) is None
    assert client.counters["malformed"] == 1


async def test_prompt_nonsense_opens_the_breaker() -> None:
    calls = 0

    def handler(request: httpx.Request) -> httpx.Response:
        nonlocal calls
        calls += 1
        return httpx.Response(200, json=_completion('{"rooms": [[[['))

    client = _client(handler, retries=0, breaker_failures=3)
    for _ in range(5):
        assert await client.analyze_frame(b"png", 320, 240) is None
    assert client.breaker.state == "open" and calls == 3
    assert client.counters["breaker_rejected"] == 2


class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.DEBUG)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


async def test_the_api_key_is_never_logged() -> None:
    seen = _Records()
    loggers = [logging.getLogger(n) for n in ("services.perception.vlm_client", "httpx")]
    for logger in loggers:
        logger.addHandler(seen)
        logger.setLevel(logging.DEBUG)

    def handler(request: httpx.Request) -> httpx.Response:
        assert request.headers["authorization"] == "Bearer k-3f9a77"
        raise httpx.ConnectError("refused", request=request)

    client = _client(handler, api_key="k-3f9a77", retries=1)
    assert await client.analyze_frame(b"png", 320, 240) is None
    assert client.counters["connection_errors"] == 2
    assert "k-3f9a77" not in repr(client.params) and "k-3f9a77" not in str(client.params)
    assert "k-3f9a77" not in client.params.model_dump_json()
    for logger in loggers:
        logger.removeHandler(seen)
    assert seen.records and not any("k-3f9a77" in r.getMessage() for r in seen.records)
