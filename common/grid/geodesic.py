"""Geodesic distances d(w_i, w_j) on the known free space (paper §IV-D, eqs. 9-10).

The planner needs, every cycle, the distance from the robot to every candidate waypoint
(the row w_0 of eq. 10, which alone decides the executed waypoint w_pi_1) and between every
pair of waypoints (the rest of the greedy order). Both are computed on a coarse graph.

**Coarse graph.** The navigable mask (free, outside the robot-radius inflation; see
:mod:`common.grid.inflation`) is split into its 4-connected components, then pooled into
blocks of ``factor`` x ``factor`` cells (``geodesic_resolution_m`` = 0.1 m: factor 2). A
block is a node when any of its cells is navigable, labelled with the largest component
label among them; nodes are 8-connected when their labels are equal, a diagonal only when
both orthogonal blocks are nodes of that label (no corner cutting); weights ``s`` and
``s*sqrt(2)``, s the block size. Every fine path maps onto a coarse path and two fine
components are never joined, so "unreachable" is exact.

**Robot row: exact on the coarse graph**, one single-source Dijkstra.

**Pairwise: one multi-source pass.** The seeds are the waypoints, the convex corners of
the navigable space (where shortest paths bend) and a lattice of nodes every
``seed_spacing_m``. One Dijkstra from all seeds at once labels every node u with its
nearest seed and the distance D(u) to it (a geodesic Voronoi partition). Every graph edge
(u, v) between the regions of seeds a and b is a path a -> u -> v -> b of length
D(u) + |uv| + D(v); the shortest such path weights the edge (a, b) of the small
Voronoi-dual graph, and a Dijkstra from each waypoint on that graph (a few thousand
nodes) gives ``D'(i, j)``.

Error of the pairwise approximation, with d the coarse-graph distance:

* ``D'(i, j) >= d(i, j)`` always (it is the length of a real path), and ``D'`` is finite
  exactly when ``d`` is (the regions follow the connected components).
* ``D'(i, j) = d(i, j)`` when a shortest path only crosses the regions of w_i and w_j.
* In general, if a shortest path crosses the regions of seeds k, entering each at a_k,
  ``D'(i, j) <= d(i, j) + 2 * sum_k D(a_k)`` (the detour to the seed and back). In open
  space the lattice makes the detours vanish (a path through a square lattice of seeds
  has exactly the octile length), and the corner seeds sit where shortest paths turn, so
  the detours that remain are small: on the synthetic houses of the tests and of
  ``bench/geometry.py``, D' exceeds the exact fine-grid distance by ~2 % on average and by
  <= 25 % (relative) for any pair, and the tests hold
  ``d_fine - (2s + 0.03 d_fine) <= D' <= 1.25 d_fine + 2s``.

Against the exact fine-grid distance, the coarse graph itself adds the snapping of both
ends to block centres (<= s*sqrt(2)/2 each) and the 8-connected metric on blocks instead of
cells (it may cut through a pinch narrower than a block inside one component): the tests
hold ``|d_coarse - d_fine| <= 2 s + 0.03 d_fine`` for the robot row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from common.msgs import GridInfo

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
LabelArray = npt.NDArray[np.int32]

_SQRT2 = math.sqrt(2.0)
#: The 8 neighbour offsets in row-major order, so CSR column indices come out sorted.
_OFFSETS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
#: The forward half of the neighbourhood (each undirected edge once): E, SW, S, SE.
_FORWARD = (4, 5, 6, 7)


@dataclass(frozen=True)
class GridGraph:
    """An 8-connected graph on the labelled cells of a grid ``info``.

    ``label[r, c]`` > 0 marks a node and its connected component (0: no node);
    ``node_of[r, c]`` is the node of cell (r, c) or -1; ``rc[n]`` the cell of node n;
    ``csr`` holds the directed edges both ways (weights in metres); ``forward`` each
    undirected edge once.
    """

    info: GridInfo
    label: LabelArray
    node_of: npt.NDArray[np.int32]
    rc: IntArray
    csr: csr_matrix
    #: Neighbour node in each forward direction (-1: no edge), shape (n, 4), and the
    #: weights [m] of those directions.
    forward: npt.NDArray[np.int32]
    forward_w: FloatArray

    @property
    def n_nodes(self) -> int:
        return int(self.rc.shape[0])

    def nodes_near(
        self, xy_m: npt.ArrayLike, snap_m: float, want_label: npt.ArrayLike | None = None
    ) -> IntArray:
        """For each (x, y): the node of its cell, else the nearest node whose centre lies
        within ``snap_m``, else -1. With ``want_label`` (one per point, 0 = any), only
        nodes of that component qualify."""
        info = self.info
        res = info.resolution_m
        pts = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
        n = pts.shape[0]
        want = (
            np.zeros(n, dtype=np.int64)
            if want_label is None
            else np.asarray(want_label, dtype=np.int64).reshape(n)
        )
        col = np.floor((pts[:, 0] - info.origin_x_m) / res).astype(np.intp)
        row = np.floor((pts[:, 1] - info.origin_y_m) / res).astype(np.intp)
        out = np.full(n, -1, dtype=np.intp)
        inside = (row >= 0) & (row < info.rows) & (col >= 0) & (col < info.cols)
        cand = np.full(n, -1, dtype=np.intp)
        cand[inside] = self.node_of[row[inside], col[inside]]
        lab = np.zeros(n, dtype=np.int64)
        lab[inside] = self.label[row[inside], col[inside]]
        good = (cand >= 0) & ((want == 0) | (lab == want))
        out[good] = cand[good]
        reach = math.ceil(snap_m / res)
        for k in np.flatnonzero(~good):
            r0, r1 = max(0, row[k] - reach), min(info.rows, row[k] + reach + 1)
            c0, c1 = max(0, col[k] - reach), min(info.cols, col[k] + reach + 1)
            if r1 <= r0 or c1 <= c0:
                continue
            win_lab = self.label[r0:r1, c0:c1]
            ok = win_lab > 0 if want[k] == 0 else win_lab == want[k]
            rr, cc = np.nonzero(ok)
            if rr.size == 0:
                continue
            cx = info.origin_x_m + (cc + c0 + 0.5) * res
            cy = info.origin_y_m + (rr + r0 + 0.5) * res
            d2 = (cx - pts[k, 0]) ** 2 + (cy - pts[k, 1]) ** 2
            best = int(np.argmin(d2))
            if d2[best] <= snap_m * snap_m:
                out[k] = self.node_of[rr[best] + r0, cc[best] + c0]
        return out

    def xy_of(self, nodes: npt.ArrayLike) -> FloatArray:
        """Cell centres (x, y) [m] of nodes, shape (N, 2)."""
        rc = self.rc[np.asarray(nodes, dtype=np.intp)]
        info = self.info
        x = info.origin_x_m + (rc[:, 1] + 0.5) * info.resolution_m
        y = info.origin_y_m + (rc[:, 0] + 0.5) * info.resolution_m
        return np.stack([x, y], axis=1)


def components(mask: BoolArray) -> tuple[LabelArray, int]:
    """4-connected components of ``mask`` (labels 1..n, 0 outside). Under the no-corner-
    cutting rule these are exactly the components of the 8-connected grid graph."""
    labels, n = ndimage.label(mask)
    return labels.astype(np.int32, copy=False), int(n)


def grid_graph(
    label: LabelArray,
    info: GridInfo,
    h_edge: BoolArray | None = None,
    v_edge: BoolArray | None = None,
) -> GridGraph:
    """The graph of the cells with ``label > 0``, 8-connected between equal labels.

    ``h_edge[r, c]`` (shape (rows, cols-1)) allows the edge (r, c)-(r, c+1) and
    ``v_edge[r, c]`` (shape (rows-1, cols)) the edge (r, c)-(r+1, c) (default: all); a
    diagonal needs the four orthogonal edges around it (no corner cutting).
    """
    rows, cols = label.shape
    res = info.resolution_m
    w = cols + 2
    pad_lab = np.zeros((rows + 2, w), dtype=np.int32)
    pad_lab[1:-1, 1:-1] = label
    flat_lab = pad_lab.reshape(-1)
    base = np.flatnonzero(flat_lab > 0)  # padded flat index of every node, row-major
    n = base.size
    pad_node = np.full((rows + 2) * w, -1, dtype=np.int32)
    pad_node[base] = np.arange(n, dtype=np.int32)
    # hp[i]: edge from padded cell i to i+1; vp[i]: edge from i to i+w.
    hp = np.zeros((rows + 2) * w, dtype=bool)
    vp = np.zeros((rows + 2) * w, dtype=bool)
    hp[base] = flat_lab[base + 1] == flat_lab[base]
    vp[base] = flat_lab[base + w] == flat_lab[base]
    if h_edge is not None:
        hp2 = hp.reshape(rows + 2, w)
        hp2[1:-1, 1:-2] &= h_edge
    if v_edge is not None:
        vp2 = vp.reshape(rows + 2, w)
        vp2[1:-2, 1:-1] &= v_edge

    def horiz(dr: int, dc: int) -> BoolArray:
        """Edge from (r+dr, c) to (r+dr, c+dc)."""
        return np.asarray(hp[base + dr * w + min(dc, 0)])

    def vert(dr: int, dc: int) -> BoolArray:
        """Edge from (r, c+dc) to (r+dr, c+dc)."""
        return np.asarray(vp[base + min(dr, 0) * w + dc])

    neigh = np.empty((n, 8), dtype=np.int32)
    ok = np.empty((n, 8), dtype=bool)
    for k, (dr, dc) in enumerate(_OFFSETS):
        neigh[:, k] = pad_node[base + dr * w + dc]
        if dr == 0:
            ok[:, k] = horiz(0, dc)
        elif dc == 0:
            ok[:, k] = vert(dr, 0)
        else:
            ok[:, k] = vert(dr, 0) & horiz(dr, dc) & horiz(0, dc) & vert(dr, dc)
    weights = np.array([res * _SQRT2 if dr and dc else res for dr, dc in _OFFSETS])
    counts = ok.sum(axis=1)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    indices = neigh[ok]
    data = np.broadcast_to(weights, (n, 8))[ok]
    csr = csr_matrix((data, indices, indptr), shape=(n, n))
    csr.has_sorted_indices = True
    rr, cc = np.divmod(base, w)
    rr -= 1
    cc -= 1
    node_of = pad_node.reshape(rows + 2, w)[1:-1, 1:-1]
    forward = np.where(ok[:, _FORWARD], neigh[:, _FORWARD], -1)
    return GridGraph(
        info=info,
        label=label,
        node_of=node_of,
        rc=np.stack([rr, cc], axis=1),
        csr=csr,
        forward=forward,
        forward_w=weights[list(_FORWARD)],
    )


def block_edges(nav: BoolArray, factor: int) -> tuple[BoolArray, BoolArray]:
    """Which neighbouring ``factor`` blocks of ``nav`` touch through a pair of adjacent
    navigable cells: (h_edge (cr, cc-1), v_edge (cr-1, cc))."""
    rows, cols = nav.shape
    f = factor
    cr, cc = -(-rows // f), -(-cols // f)
    padded = np.zeros((cr * f, cc * f), dtype=bool)
    padded[:rows, :cols] = nav
    left = padded[:, f - 1 :: f][:, : cc - 1]
    right = padded[:, f::f][:, : cc - 1]
    h_edge: BoolArray = np.asarray((left & right).reshape(cr, f, cc - 1).any(axis=1))
    top = padded[f - 1 :: f, :][: cr - 1]
    bottom = padded[f::f, :][: cr - 1]
    v_edge: BoolArray = np.asarray((top & bottom).reshape(cr - 1, cc, f).any(axis=2))
    return h_edge, v_edge


def coarsen_labels(label: LabelArray, info: GridInfo, factor: int) -> tuple[LabelArray, GridInfo]:
    """Pool labels into ``factor`` x ``factor`` blocks (the largest label of the block)."""
    if factor <= 1:
        return label, info
    rows, cols = label.shape
    cr, cc = -(-rows // factor), -(-cols // factor)
    padded = np.zeros((cr * factor, cc * factor), dtype=np.int32)
    padded[:rows, :cols] = label
    pooled = padded[0::factor, 0::factor].copy()
    for i in range(factor):
        for j in range(factor):
            if i or j:
                np.maximum(pooled, padded[i::factor, j::factor], out=pooled)
    cinfo = GridInfo(
        resolution_m=info.resolution_m * factor,
        origin_x_m=info.origin_x_m,
        origin_y_m=info.origin_y_m,
        rows=cr,
        cols=cc,
    )
    return pooled, cinfo


@dataclass(frozen=True)
class CoarseGraph:
    """The coarse graph of a navigable mask, with the fine component labels (to snap a
    point to a node of its own component)."""

    graph: GridGraph
    fine_label: LabelArray
    fine_info: GridInfo

    def nodes_for(self, xy_m: npt.ArrayLike, snap_m: float) -> IntArray:
        """The node of each point: of the point's own component when its cell is
        navigable, else the nearest node within ``snap_m`` (-1: none)."""
        pts = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
        info = self.fine_info
        col = np.floor((pts[:, 0] - info.origin_x_m) / info.resolution_m).astype(np.intp)
        row = np.floor((pts[:, 1] - info.origin_y_m) / info.resolution_m).astype(np.intp)
        inside = (row >= 0) & (row < info.rows) & (col >= 0) & (col < info.cols)
        want = np.zeros(pts.shape[0], dtype=np.int64)
        want[inside] = self.fine_label[row[inside], col[inside]]
        return self.graph.nodes_near(pts, snap_m, want)


def coarse_graph(nav: BoolArray, info: GridInfo, resolution_m: float) -> CoarseGraph:
    """The coarse graph of the navigable mask at about ``resolution_m`` per node."""
    factor = max(1, round(resolution_m / info.resolution_m))
    fine_label, _ = components(nav)
    label, cinfo = coarsen_labels(fine_label, info, factor)
    if factor > 1:
        h_edge, v_edge = block_edges(nav, factor)
        graph = grid_graph(label, cinfo, h_edge, v_edge)
    else:
        graph = grid_graph(label, cinfo)
    return CoarseGraph(graph=graph, fine_label=fine_label, fine_info=info)


def distances_from_node(graph: GridGraph, source: int, targets: IntArray) -> FloatArray:
    """Exact graph distances [m] from node ``source`` to ``targets`` (inf: unreachable,
    or a node -1)."""
    out = np.full(targets.shape[0], np.inf)
    if source < 0:
        return out
    dist = dijkstra(graph.csr, directed=True, indices=source)
    ok = targets >= 0
    out[ok] = dist[targets[ok]]
    return out


def corner_nodes(graph: GridGraph) -> IntArray:
    """Nodes at a convex corner of the obstacles: a diagonal neighbour is not a node of
    the same label while both cells beside it are."""
    lab = graph.label
    rows, cols = lab.shape
    pad = np.zeros((rows + 2, cols + 2), dtype=np.int32)
    pad[1:-1, 1:-1] = lab

    def same(dr: int, dc: int) -> BoolArray:
        return np.asarray(pad[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols] == lab)

    corner = np.zeros((rows, cols), dtype=bool)
    for dr in (-1, 1):
        for dc in (-1, 1):
            corner |= ~same(dr, dc) & same(dr, 0) & same(0, dc)
    corner &= lab > 0
    return graph.node_of[corner].astype(np.intp)


def lattice_nodes(graph: GridGraph, spacing_m: float) -> IntArray:
    """Nodes on a square lattice of about ``spacing_m``."""
    step = max(1, round(spacing_m / graph.info.resolution_m))
    rc = graph.rc
    return np.flatnonzero((rc[:, 0] % step == 0) & (rc[:, 1] % step == 0)).astype(np.intp)


def voronoi_pairwise(
    graph: GridGraph, nodes: IntArray, seed_spacing_m: float = 0.5, corners: bool = True
) -> FloatArray:
    """The approximation D'(i, j) of the module docstring between the nodes (-1: not on
    the graph, inf to everything else; 0 between entries on the same node)."""
    k = nodes.shape[0]
    out = np.full((k, k), np.inf)
    np.fill_diagonal(out, 0.0)
    on = np.flatnonzero(nodes >= 0)
    if on.size == 0 or graph.n_nodes == 0:
        return out
    extra = [lattice_nodes(graph, seed_spacing_m)] if seed_spacing_m > 0 else []
    if corners:
        extra.append(corner_nodes(graph))
    seeds = np.unique(np.concatenate([nodes[on], *extra]))
    m = seeds.size
    dist, _pred, src = dijkstra(
        graph.csr, directed=True, indices=seeds, min_only=True, return_predecessors=True
    )
    region = np.full(graph.n_nodes, -1, dtype=np.intp)
    reached = src >= 0
    region[reached] = np.searchsorted(seeds, src[reached])

    # Boundary edges: graph edges (each once) between different regions.
    keys: list[IntArray] = []
    lengths: list[FloatArray] = []
    for k in range(graph.forward.shape[1]):
        v = graph.forward[:, k]
        rv = np.where(v >= 0, region[v], -1)
        cross = np.flatnonzero((rv != region) & (rv >= 0) & (region >= 0))
        if cross.size:
            a, b = region[cross], rv[cross]
            keys.append(np.minimum(a, b) * m + np.maximum(a, b))
            lengths.append(dist[cross] + graph.forward_w[k] + dist[v[cross]])
    if keys:
        key = np.concatenate(keys)
        length = np.concatenate(lengths)
        order = np.argsort(key, kind="stable")
        key, length = key[order], length[order]
        first = np.ones(key.size, dtype=bool)
        first[1:] = key[1:] != key[:-1]
        starts = np.flatnonzero(first)
        key, length = key[starts], np.minimum.reduceat(length, starts)
        ia, ib = key // m, key % m
        dual = csr_matrix(
            (
                np.concatenate([length, length]),
                (np.concatenate([ia, ib]), np.concatenate([ib, ia])),
            ),
            shape=(m, m),
        )
    else:
        dual = csr_matrix((m, m))
    uniq, inverse = np.unique(nodes[on], return_inverse=True)
    at = np.searchsorted(seeds, uniq)
    d = dijkstra(dual, directed=True, indices=at)[:, at]
    d = np.minimum(d, d.T)  # both are lengths of real paths; summation order differs
    out[np.ix_(on, on)] = d[np.ix_(inverse, inverse)]
    np.fill_diagonal(out, 0.0)
    return out


def exact_pairwise(graph: GridGraph, nodes: IntArray) -> FloatArray:
    """Exact graph distances between the nodes, one Dijkstra per node (the reference)."""
    k = nodes.shape[0]
    out = np.full((k, k), np.inf)
    np.fill_diagonal(out, 0.0)
    on = np.flatnonzero(nodes >= 0)
    if on.size == 0:
        return out
    dist = dijkstra(graph.csr, directed=True, indices=nodes[on])
    out[np.ix_(on, on)] = dist[:, nodes[on]]
    return out
