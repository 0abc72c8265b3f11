"""The VLM stub as a process: an HTTP server, not a lockstep participant.

``python -m services.vlm_stub [--host H] [--port P] [--seed N] [--box-mode M] ...``;
settings come from ``COEXPLORE_VLM_STUB__*`` and the options override them.
"""

from __future__ import annotations

import argparse
import asyncio
import logging

from common.scene.params import VlmStubParams
from common.settings import Settings
from services.vlm_stub import server

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of the stub process (each overrides its ``settings.vlm_stub`` field)."""
    parser.add_argument("--host", help="address to listen on")
    parser.add_argument("--port", type=int, help="port to listen on (0: any free port)")
    parser.add_argument("--seed", type=int, help="seed of the error model")
    parser.add_argument("--box-mode", choices=("pixels", "norm1000"), help="box convention")
    parser.add_argument("--latency-mean-s", type=float, help="simulated latency mean [s]")
    parser.add_argument("--latency-std-s", type=float, help="simulated latency std [s]")
    parser.add_argument("--placement-annotations", help="ProcTHOR placement-annotations.json")


def build(settings: Settings, args: argparse.Namespace) -> VlmStubParams:
    """The stub's parameters: ``settings.vlm_stub`` with the command-line overrides."""
    overrides = {
        "host": getattr(args, "host", None),
        "port": getattr(args, "port", None),
        "seed": getattr(args, "seed", None),
        "box_mode": getattr(args, "box_mode", None),
        "latency_mean_s": getattr(args, "latency_mean_s", None),
        "latency_std_s": getattr(args, "latency_std_s", None),
        "placement_annotations_path": getattr(args, "placement_annotations", None),
    }
    base = settings.vlm_stub.model_dump()
    base.update({k: v for k, v in overrides.items() if v is not None})
    return VlmStubParams.model_validate(base)


async def serve(settings: Settings, args: argparse.Namespace, stop: asyncio.Event) -> int:
    """Run the stub until ``stop`` is set; 0 on a clean stop."""
    params = build(settings, args)
    running = await server.start(params)
    log.info(
        "VLM stub listening on %s (seed %d, boxes %s)", running.url, params.seed, params.box_mode
    )
    try:
        await stop.wait()
    finally:
        await running.stop()
    return 0
