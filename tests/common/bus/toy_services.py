"""The smallest services that exercise the lockstep protocol: a clock master that counts
and moves towards a goal, a participant that doubles what it hears, a controller that
sets the master's goal from the doubled value."""

from __future__ import annotations

from common import keys
from common.bus.service import Input, RequestHandler, TickContext
from common.msgs import Message, Pose2D, PoseStamped


class ToyMaster:
    name = "sim_bridge"
    period_ticks = 1

    def __init__(self, robot: str, ticks: int) -> None:
        self.robot = robot
        self.ticks = ticks
        self.x = 0.0
        self.goal = 0.0
        self.trace: list[float] = []
        self.inputs = [Input(keys.nav_goal(robot), PoseStamped, producer="controller", lag=1)]

    def queryables(self) -> dict[str, RequestHandler]:
        return {}

    def health_detail(self) -> tuple[str, str]:
        return ("ok", "")

    async def on_tick(self, ctx: TickContext) -> None:
        for msg in ctx.inbox[keys.nav_goal(self.robot)]:
            assert isinstance(msg, PoseStamped)
            self.goal = msg.pose.x_m
        self.x += 0.5 * (self.goal - self.x)
        self.trace.append(self.x)
        key = keys.pose(self.robot)
        ctx.publish(
            key, PoseStamped(header=ctx.header(key), pose=Pose2D(x_m=self.x, y_m=0, yaw_rad=0))
        )
        ctx.final = ctx.tick + 1 >= self.ticks


class ToyDoubler:
    name = "mapping"
    period_ticks = 1

    def __init__(self, robot: str) -> None:
        self.robot = robot
        self.inputs = [Input(keys.pose(robot), PoseStamped, producer="sim_bridge")]
        self.seen: list[int] = []

    def queryables(self) -> dict[str, RequestHandler]:
        return {}

    def health_detail(self) -> tuple[str, str]:
        return ("ok", "")

    async def on_tick(self, ctx: TickContext) -> None:
        for msg in ctx.inbox[keys.pose(self.robot)]:
            assert isinstance(msg, PoseStamped)
            self.seen.append(msg.header.tick)
            key = keys.frontiers(self.robot)
            out: Message = PoseStamped(
                header=ctx.header(key), pose=Pose2D(x_m=2 * msg.pose.x_m + 1, y_m=0, yaw_rad=0)
            )
            ctx.publish(key, out)


class ToyController:
    name = "controller"
    period_ticks = 2

    def __init__(self, robot: str) -> None:
        self.robot = robot
        self.inputs = [Input(keys.frontiers(robot), PoseStamped, producer="mapping")]

    def queryables(self) -> dict[str, RequestHandler]:
        return {}

    def health_detail(self) -> tuple[str, str]:
        return ("ok", "")

    async def on_tick(self, ctx: TickContext) -> None:
        latest = ctx.latest(keys.frontiers(self.robot))
        if isinstance(latest, PoseStamped):
            key = keys.nav_goal(self.robot)
            ctx.publish(key, PoseStamped(header=ctx.header(key), pose=latest.pose))
