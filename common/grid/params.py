"""Parameters of the occupancy grid and the geometric engine (paper §IV-A, §V "Mapping")."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class GridParams(BaseModel):
    """Occupancy grid at 0.05 m with log-odds updates; frontier and geodesic settings.

    Log-odds values are dimensionless (natural log of p/(1-p)); 0 is "never observed".
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: Cell size [m] (paper §V "Mapping": 0.05 m).
    resolution_m: float = 0.05
    #: Log-odds added to the cell where a beam ends (a hit), once per scan.
    log_odds_hit: float = 0.85
    #: Log-odds added to every cell a beam passes through, once per scan.
    log_odds_miss: float = -0.4
    #: Clamping bounds of the log-odds, so a cell can change its mind.
    log_odds_min: float = -2.0
    log_odds_max: float = 3.5
    #: A cell is occupied at log-odds >= this (p >= 0.65): one hit suffices.
    occupied_threshold: float = 0.6
    #: A cell is free at log-odds <= this (p <= 0.41): one pass-through beam suffices.
    free_threshold: float = -0.35
    #: Distance between samples along a beam, in cells (1.0: one sample per cell size).
    ray_step_cells: float = 1.0
    #: Beams shorter than this [m] are ignored (self-hits, invalid returns).
    range_min_m: float = 0.05
    #: When the grid grows, it grows by at least this much [m] beyond what is needed.
    grow_margin_m: float = 2.0
    #: The grid never holds more cells than this (16 M: 200 m x 200 m at 0.05 m, 64 MB of
    #: log-odds); a scan that would grow it further is refused
    #: (:class:`common.grid.occupancy.GridTooLarge`).
    max_cells: int = Field(default=16_000_000, ge=1)
    #: Robot radius [m] for obstacle inflation (navigable space, paper §IV-A).
    robot_radius_m: float = 0.18
    #: How much less than ``robot_radius_m`` [m] the inflation is where nothing else reaches
    #: a place (a squeeze: a gap between two pieces of furniture). A mapped obstacle is up
    #: to a cell thicker towards the lidar than the true one: a surface on a cell boundary
    #: ends about half the beams in the cell before it, and one hit marks a cell. So a
    #: 0.40 m gap the houses' 0.2 m agent walks can be mapped 0.30 m wide (6 free cells),
    #: closed at the robot's radius and open at 0.14 m, where the route keeps to the
    #: gap's middle two cells, 0.20 m from the true edges. Routes take a squeeze only
    #: where no other way reaches the goal, and keep the full inflation everywhere else
    #: (:func:`common.grid.paths.plan_route`'s ``preferred`` cells).
    squeeze_m: float = Field(default=0.04, ge=0.0)
    #: Frontier clusters with fewer free cells are dropped (noise).
    frontier_min_cells: int = 8
    #: Frontier clusters longer than this [m] are split into pieces of about this length.
    frontier_split_m: float = 2.0
    #: A frontier waypoint is snapped to a reachable free cell within this radius [m].
    frontier_snap_m: float = 1.0
    #: Cell size [m] of the coarse grid of the robot's distances and of the path corridor.
    geodesic_resolution_m: float = 0.1
    #: Cell size [m] of the graph of the one-pass pairwise waypoint distances: twice
    #: ``geodesic_resolution_m`` (built from that graph, 4x fewer nodes), equal to it (the
    #: same graph), or any multiple of the cell (see common/grid/geodesic.py).
    pairwise_resolution_m: float = 0.2
    #: Spacing [m] of the lattice of extra seeds of the one-pass pairwise distances, and
    #: the least spacing [m] between the corner seeds (see common/grid/geodesic.py).
    pairwise_seed_spacing_m: float = 0.8
    pairwise_corner_spacing_m: float = 0.3
    #: The mapping service publishes a full snapshot every this many seconds [s].
    snapshot_period_s: float = 2.0
    #: ... and recomputes the frontiers at most every this many seconds [s] (the planner
    #: runs at 2 Hz); in between it republishes the last list.
    frontier_period_s: float = 0.5
    #: Side of a square delta tile [cells]; the grid grows in whole tiles.
    tile_cells: int = 32
    #: Directory where the mapping service persists its map to survive a restart
    #: (a snapshot at every snapshot period plus a journal of the scans since); ``None``
    #: disables persistence.
    state_dir: str | None = None
    #: Mark a scan's beam samples in a loop compiled with numba on first use (the same
    #: float32 arithmetic, the same cells) instead of in numpy arrays: the benchmark path.
    compiled_scans: bool = False

    def squeezed(self) -> GridParams:
        """These parameters with the inflation of a squeeze (``robot_radius_m -
        squeeze_m``): where the robot can go at all."""
        return self.model_copy(update={"robot_radius_m": self.robot_radius_m - self.squeeze_m})
