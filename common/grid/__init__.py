"""The geometric layer M_k (paper §IV-A, §IV-C, §IV-D).

* :mod:`common.grid.occupancy`: the log-odds occupancy grid, scan integration, snapshots
  and deltas on the wire, :class:`~common.grid.occupancy.GridAssembler`, coverage.
* :mod:`common.grid.geometric_map`: what the planner calls -- ``GeometricMap``,
  ``distances_from``, ``pairwise_distances``, ``distance_step``, ``plan_path``.
* :mod:`common.grid.frontiers`, :mod:`common.grid.inflation`, :mod:`common.grid.geodesic`,
  :mod:`common.grid.paths`: the algorithms behind it.
* :mod:`common.grid.synthetic`: multi-room test maps and a simulated lidar.
"""
