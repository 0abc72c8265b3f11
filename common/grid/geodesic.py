"""Geodesic distances d(w_i, w_j) on the known free space (paper §IV-D, eqs. 9-10).

The planner needs, every cycle, the distance from the robot to every candidate waypoint
(the row w_0 of eq. 10, which alone decides the executed waypoint w_pi_1) and between every
pair of waypoints (the rest of the greedy order, re-solved every cycle). Both are computed
on coarse graphs of the navigable space.

**Coarse graph.** The navigable mask (free, outside the robot-radius inflation; see
:mod:`common.grid.inflation`) is pooled into blocks of ``factor`` x ``factor`` cells. A
block is a node when any of its cells is navigable; two neighbouring blocks are joined
when two of their cells are adjacent across the shared side and both navigable; a
diagonal needs the four orthogonal joins around it (no corner cutting). Weights are ``s``
and ``s*sqrt(2)``, s the block size. A point is located on its nearest navigable fine
cell, which gives its node and its fine connected component. Every fine path maps onto a
coarse path, and pairs in different fine components are set to inf, so reachability is
exactly that of the fine grid.

**Robot row: exact on the coarse graph** at ``geodesic_resolution_m`` (0.1 m), one
single-source Dijkstra.

**Pairwise: one multi-source pass** on the graph at ``pairwise_resolution_m`` (0.2 m:
2 x 2 groups of the 0.1 m blocks, see :func:`coarser_graph`). The seeds are the
waypoints, the convex corners of the navigable space (where shortest paths bend; at most
one per ``pairwise_corner_spacing_m``) and a lattice of nodes every
``pairwise_seed_spacing_m``. One Dijkstra from all seeds at once labels every node u with
its nearest seed and the distance D(u) to it (a geodesic Voronoi partition). Every graph
edge (u, v) between the regions of seeds a and b is a path a -> u -> v -> b of length
D(u) + |uv| + D(v); the shortest such path weights the edge (a, b) of the small
Voronoi-dual graph (~1000 nodes for a 25 m x 25 m house), and a Dijkstra from each
waypoint on that graph gives ``D'(i, j)``.

Error of the pairwise approximation, with d the coarse-graph distance:

* ``D'(i, j) >= d(i, j)`` always (it is the length of a real path).
* ``D'(i, j) = d(i, j)`` when a shortest path only crosses the regions of w_i and w_j.
* In general, if a shortest path crosses the regions of seeds k, entering each at a_k,
  ``D'(i, j) <= d(i, j) + 2 * sum_k D(a_k)`` (the detour to the seed and back). In open
  space the lattice keeps the detours small (a path along a square lattice of seeds has
  the octile length; other directions zig-zag through the seeds: in an empty 10 m room
  D' - d reaches ~1 m on the longest pairs with the 0.8 m lattice, ~0.3 m with 0.5 m),
  and the corner seeds sit where shortest paths turn. Against exact fine-grid Dijkstra,
  D' is ~5 % long on average on the synthetic houses of ``bench/geometry.py``, and the
  tests hold ``d_fine - (2s + 0.03 d_fine) <= D' <= 1.25 d_fine + 2s`` (s = 0.2 m, the
  block size of the pairwise graph).

Against the exact fine-grid distance the coarse graph itself adds the snapping of both
ends to block centres (<= s*sqrt(2)/2 each) and the 8-connected metric on blocks instead
of cells: the tests hold ``|d_coarse - d_fine| <= 2 s + 0.03 d_fine`` (s = 0.1 m) for
the robot row. Slivers: where a sliver of non-navigable cells thinner than a block
separates two parts of one component, a block holding cells of both sides would let the
coarse graph cut through (a distance shorter than the fine one; never an unreachable
pair made reachable, components come from the fine grid). Neighbouring blocks are joined
only through adjacent navigable cells, so a 2 x 2 block can be cut through only along its
diagonal; a coarser block whose parts are not connected inside it stands for its
largest part only (the pairs this disconnects are computed exactly on the finer graph; a
pair whose route ran through a left-out part gets a detour).
``bench/geometry.py`` reports the share of pairs within the bounds (> 99.7 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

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
    is_node = label > 0
    pad_lab = np.zeros((rows + 2, w), dtype=np.int32)
    pad_lab[1:-1, 1:-1] = label
    base = np.flatnonzero(pad_lab.reshape(-1) > 0)  # padded flat index of each node
    n = base.size
    pad_node = np.full((rows + 2) * w, -1, dtype=np.int32)
    pad_node[base] = np.arange(n, dtype=np.int32)
    # hp[1+r, 1+c]: edge (r, c)-(r, c+1); vp[1+r, 1+c]: edge (r, c)-(r+1, c).
    hp = np.zeros((rows + 2, w), dtype=bool)
    vp = np.zeros((rows + 2, w), dtype=bool)
    hp[1:-1, 1:-2] = (label[:, :-1] == label[:, 1:]) & is_node[:, :-1]
    vp[1:-2, 1:-1] = (label[:-1, :] == label[1:, :]) & is_node[:-1, :]
    if h_edge is not None:
        hp[1:-1, 1:-2] &= h_edge
    if v_edge is not None:
        vp[1:-2, 1:-1] &= v_edge
    hf, vf = hp.reshape(-1), vp.reshape(-1)
    # Orthogonal edges at each node, then diagonals through both orthogonal neighbours
    # (gathers at the nodes: cheaper than masking whole arrays eight times).
    east, west = hf[base], hf[base - 1]
    south, north = vf[base], vf[base - w]
    ok = np.empty((n, 8), dtype=bool)
    ok[:, 0] = north & hf[base - w - 1] & west & vf[base - w - 1]  # (-1, -1)
    ok[:, 1] = north
    ok[:, 2] = north & hf[base - w] & east & vf[base - w + 1]  # (-1, +1)
    ok[:, 3] = west
    ok[:, 4] = east
    ok[:, 5] = south & hf[base + w - 1] & west & vf[base - 1]  # (+1, -1)
    ok[:, 6] = south
    ok[:, 7] = south & hf[base + w] & east & vf[base + 1]  # (+1, +1)
    offsets = np.array([dr * w + dc for dr, dc in _OFFSETS], dtype=np.intp)
    neigh = pad_node[base[:, None] + offsets[None, :]]
    counts = np.zeros(n, dtype=np.int64)
    for k in range(8):
        counts += ok[:, k]  # (a row sum of a narrow bool array is slow in numpy)
    weights = np.array([res * _SQRT2 if dr and dc else res for dr, dc in _OFFSETS])
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    indices = neigh[ok]
    data = np.broadcast_to(weights, (n, 8))[ok]
    csr = csr_matrix((data, indices, indptr), shape=(n, n))
    csr.has_sorted_indices = True
    rr, cc = np.divmod(base, w)
    node_of = pad_node.reshape(rows + 2, w)[1:-1, 1:-1]
    forward = np.where(ok[:, _FORWARD], neigh[:, _FORWARD], -1)
    return GridGraph(
        info=info,
        label=label,
        node_of=node_of,
        rc=np.stack([rr - 1, cc - 1], axis=1),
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
    across = padded[:, f - 1 :: f][:, : cc - 1] & padded[:, f::f][:, : cc - 1]
    h_edge = across[0::f].copy()
    for i in range(1, f):
        h_edge |= across[i::f]
    down = padded[f - 1 :: f, :][: cr - 1] & padded[f::f, :][: cr - 1]
    v_edge = down[:, 0::f].copy()
    for i in range(1, f):
        v_edge |= down[:, i::f]
    return h_edge, v_edge


def split_blocks(nav: BoolArray, factor: int) -> BoolArray:
    """Blocks (cr, cc) whose navigable cells fall into several 4-connected pieces inside
    the block: a sliver of non-navigable cells crosses them."""
    rows, cols = nav.shape
    f = factor
    cr, cc = -(-rows // f), -(-cols // f)
    spaced = np.zeros((cr, f + 1, cc, f + 1), dtype=bool)
    padded = np.zeros((cr * f, cc * f), dtype=bool)
    padded[:rows, :cols] = nav
    spaced[:, :f, :, :f] = padded.reshape(cr, f, cc, f)
    labels, _ = ndimage.label(spaced.reshape(cr * (f + 1), cc * (f + 1)))
    local = labels.reshape(cr, f + 1, cc, f + 1)
    big = np.iinfo(labels.dtype).max
    top = np.zeros((cr, cc), dtype=labels.dtype)
    low = np.full((cr, cc), big, dtype=labels.dtype)
    for i in range(f):
        for j in range(f):
            piece = local[:, i, :, j]
            np.maximum(top, piece, out=top)
            np.minimum(low, np.where(piece > 0, piece, big), out=low)
    return np.asarray((top > 0) & (low != top), dtype=bool)


def coarsen_labels(
    label: npt.NDArray[np.integer[Any]], info: GridInfo, factor: int
) -> tuple[LabelArray, GridInfo]:
    """Pool labels into ``factor`` x ``factor`` blocks (the largest label of the block)."""
    if factor <= 1:
        return label.astype(np.int32, copy=False), info
    rows, cols = label.shape
    cr, cc = -(-rows // factor), -(-cols // factor)
    padded = np.zeros((cr * factor, cc * factor), dtype=label.dtype)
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
    return pooled.astype(np.int32, copy=False), cinfo


@dataclass(frozen=True)
class CoarseGraph:
    """The coarse graph of a navigable mask, with the fine component labels: a point is
    located on its nearest navigable fine cell, which gives its component and the node of
    its block; two points are connected exactly when their components are equal."""

    graph: GridGraph
    fine_label: LabelArray
    fine_info: GridInfo
    factor: int
    #: Blocks of ``member_factor`` fine cells that the node of their group stands for
    #: (None: all); a point in another block is located on a neighbouring group.
    member: BoolArray | None = None
    member_factor: int = 1
    _sssp: dict[int, tuple[FloatArray, npt.NDArray[np.int32]]] = field(
        default_factory=dict, repr=False, compare=False
    )

    def sssp(self, source: int) -> tuple[FloatArray, npt.NDArray[np.int32]]:
        """Distances and predecessors of a Dijkstra from node ``source`` (cached: the
        robot's distances and the route to the chosen waypoint share one)."""
        if source not in self._sssp:
            dist, pred = dijkstra(
                self.graph.csr, directed=True, indices=source, return_predecessors=True
            )
            self._sssp[source] = (dist, pred)
        return self._sssp[source]

    def locate(self, xy_m: npt.ArrayLike, snap_m: float) -> tuple[IntArray, npt.NDArray[np.int64]]:
        """(nodes, components) of the points: the nearest navigable fine cell within
        ``snap_m`` (the point's own when navigable); -1 and 0 when there is none."""
        pts = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
        info = self.fine_info
        res = info.resolution_m
        n = pts.shape[0]
        col = np.floor((pts[:, 0] - info.origin_x_m) / res).astype(np.intp)
        row = np.floor((pts[:, 1] - info.origin_y_m) / res).astype(np.intp)
        inside = (row >= 0) & (row < info.rows) & (col >= 0) & (col < info.cols)
        comp = np.zeros(n, dtype=np.int64)
        comp[inside] = self.fine_label[row[inside], col[inside]]
        cell_r, cell_c = row.copy(), col.copy()
        reach = math.ceil(snap_m / res)
        for k in np.flatnonzero(comp == 0):
            r0, r1 = max(0, row[k] - reach), min(info.rows, row[k] + reach + 1)
            c0, c1 = max(0, col[k] - reach), min(info.cols, col[k] + reach + 1)
            if r1 <= r0 or c1 <= c0:
                continue
            rr, cc = np.nonzero(self.fine_label[r0:r1, c0:c1])
            if rr.size == 0:
                continue
            cx = info.origin_x_m + (cc + c0 + 0.5) * res
            cy = info.origin_y_m + (rr + r0 + 0.5) * res
            d2 = (cx - pts[k, 0]) ** 2 + (cy - pts[k, 1]) ** 2
            best = int(np.argmin(d2))
            if d2[best] <= snap_m * snap_m:
                cell_r[k], cell_c[k] = rr[best] + r0, cc[best] + c0
                comp[k] = self.fine_label[cell_r[k], cell_c[k]]
        nodes = np.full(n, -1, dtype=np.intp)
        ok = comp > 0
        f = self.factor
        node_of = self.graph.node_of
        nodes[ok] = node_of[cell_r[ok] // f, cell_c[ok] // f]
        outside = np.zeros(n, dtype=bool)
        if self.member is not None:
            mf = self.member_factor
            outside[ok] = ~self.member[cell_r[ok] // mf, cell_c[ok] // mf]
            nodes[outside] = -1
        for k in np.flatnonzero(ok & (nodes < 0)):  # the block is not a node: a neighbour
            br, bc = cell_r[k] // f, cell_c[k] // f
            r0, c0 = max(0, br - 1), max(0, bc - 1)
            win = node_of[r0 : br + 2, c0 : bc + 2].copy()
            if outside[k]:
                win[br - r0, bc - c0] = -1  # its own group stands for another part
            wr, wc = np.nonzero(win >= 0)
            if wr.size:
                d2 = ((wr + r0 + 0.5) * f - cell_r[k] - 0.5) ** 2 + (
                    (wc + c0 + 0.5) * f - cell_c[k] - 0.5
                ) ** 2
                j = int(np.argmin(d2))
                nodes[k] = win[wr[j], wc[j]]
        return nodes, comp

    def nodes_for(self, xy_m: npt.ArrayLike, snap_m: float) -> IntArray:
        """The node of each point (see :meth:`locate`; -1: none)."""
        return self.locate(xy_m, snap_m)[0]


def coarse_graph(
    nav: BoolArray, info: GridInfo, resolution_m: float, fine_label: LabelArray | None = None
) -> CoarseGraph:
    """The coarse graph of the navigable mask at about ``resolution_m`` per node
    (``fine_label``: the components of ``nav``, if already computed). A block is a node
    when any of its cells is navigable; neighbouring blocks are joined when two of their
    cells are adjacent and navigable (see :func:`block_edges`)."""
    factor = max(1, round(resolution_m / info.resolution_m))
    if fine_label is None:
        fine_label, _ = components(nav)
    if factor > 1:
        pooled, cinfo = coarsen_labels(nav.view(np.int8), info, factor)
        if factor > 2:
            # A block crossed by a sliver would join its two sides: it is no node (a 2x2
            # block can only be split diagonally, which the corner rule mostly covers).
            pooled[split_blocks(nav, factor)] = 0
        h_edge, v_edge = block_edges(nav, factor)
        graph = grid_graph(pooled, cinfo, h_edge, v_edge)
    else:
        graph = grid_graph(fine_label, info)
    return CoarseGraph(graph=graph, fine_label=fine_label, fine_info=info, factor=factor)


def coarser_graph(parent: CoarseGraph) -> CoarseGraph:
    """The graph of 2 x 2 groups of ``parent``'s blocks, built from ``parent`` alone.

    Every group holding a block is a node. When a sliver splits a group (its blocks are
    not all connected inside it by ``parent``'s edges), the node stands for its largest
    connected part only: joining all parts would let paths cut through the sliver.
    Neighbouring groups are joined when an edge of ``parent`` crosses between blocks of
    their parts; points in a left-out block are located on a neighbouring group."""
    g = parent.graph
    rows1, cols1 = g.label.shape
    cr, cc = -(-rows1 // 2), -(-cols1 // 2)
    node = np.zeros((2 * cr, 2 * cc), dtype=bool)
    node[:rows1, :cols1] = g.label > 0
    east = np.zeros((2 * cr, 2 * cc), dtype=bool)  # edge (r, c)-(r, c+1) of the parent
    south = np.zeros((2 * cr, 2 * cc), dtype=bool)  # edge (r, c)-(r+1, c)
    east[g.rc[:, 0], g.rc[:, 1]] = g.forward[:, 0] >= 0
    south[g.rc[:, 0], g.rc[:, 1]] = g.forward[:, 2] >= 0
    # The blocks of a group: a b / c d; its inner edges; the part of each block.
    present = [node[0::2, 0::2], node[0::2, 1::2], node[1::2, 0::2], node[1::2, 1::2]]
    inner = (
        (0, 1, east[0::2, 0::2]),
        (2, 3, east[1::2, 0::2]),
        (0, 2, south[0::2, 0::2]),
        (1, 3, south[0::2, 1::2]),
    )
    count = present[0].astype(np.int8) + present[1] + present[2] + present[3]
    edges = inner[0][2].astype(np.int8) + inner[1][2] + inner[2][2] + inner[3][2]
    # A 2 x 2 block graph (a 4-cycle) with p blocks is connected iff it has >= p-1 edges.
    split = np.nonzero((count > 0) & (edges < count - 1))
    keep = [blk.copy() for blk in present]
    if split[0].size:  # few: label the parts of these groups only
        pres = [blk[split] for blk in present]
        part = [np.full(split[0].size, k, dtype=np.int8) for k in range(4)]
        for _ in range(3):  # propagate the smallest index along the inner edges
            for x, y, edge in inner:
                e = edge[split]
                low = np.minimum(part[x], part[y])
                part[x] = np.where(e, low, part[x])
                part[y] = np.where(e, low, part[y])
        sizes = np.zeros((4, split[0].size), dtype=np.int8)
        for k in range(4):
            for blk in range(4):
                sizes[k] += pres[blk] & (part[blk] == k)
        best = np.argmax(sizes, axis=0)
        for blk in range(4):
            keep[blk][split] = pres[blk] & (part[blk] == best)
    a, b, c, d = keep
    h_edge = ((east[0::2, 1::2] & b)[:, :-1] & a[:, 1:]) | (
        (east[1::2, 1::2] & d)[:, :-1] & c[:, 1:]
    )
    v_edge = ((south[1::2, 0::2] & c)[:-1] & a[1:]) | ((south[1::2, 1::2] & d)[:-1] & b[1:])
    member = np.zeros((2 * cr, 2 * cc), dtype=bool)
    member[0::2, 0::2], member[0::2, 1::2], member[1::2, 0::2], member[1::2, 1::2] = keep
    cinfo = GridInfo(
        resolution_m=g.info.resolution_m * 2,
        origin_x_m=g.info.origin_x_m,
        origin_y_m=g.info.origin_y_m,
        rows=cr,
        cols=cc,
    )
    whole = (present[0] | present[1] | present[2] | present[3]).astype(np.int32)
    graph = grid_graph(whole, cinfo, h_edge, v_edge)
    return CoarseGraph(
        graph=graph,
        fine_label=parent.fine_label,
        fine_info=parent.fine_info,
        factor=parent.factor * 2,
        member=member[:rows1, :cols1],
        member_factor=parent.factor,
    )


def mask_components(d: FloatArray, comp_a: npt.ArrayLike, comp_b: npt.ArrayLike) -> FloatArray:
    """``d`` with inf wherever the fine components differ or are 0 (no cell)."""
    a = np.asarray(comp_a).reshape(-1, 1) if d.ndim == 2 else np.asarray(comp_a)
    b = np.asarray(comp_b).reshape(1, -1) if d.ndim == 2 else np.asarray(comp_b)
    return np.where((a == b) & (a > 0) & (b > 0), d, np.inf)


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
    single = bool(lab.max(initial=0) <= 1)  # one label (pooled graphs): compare masks
    mask = pad > 0

    def same(dr: int, dc: int) -> BoolArray:
        if single:
            return np.asarray(mask[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols])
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


def voronoi_dual(graph: GridGraph, seeds: IntArray) -> csr_matrix:
    """The Voronoi-dual graph of the (sorted, unique) ``seeds``: one multi-source
    Dijkstra labels every node with its nearest seed; every graph edge (u, v) between two
    regions a, b is a path a -> u -> v -> b of length D(u) + |uv| + D(v), and the
    shortest one weights the dual edge (a, b). Node i of the dual is ``seeds[i]``."""
    m = seeds.size
    dist, _pred, src = dijkstra(
        graph.csr, directed=True, indices=seeds, min_only=True, return_predecessors=True
    )
    lut = np.full(graph.n_nodes, -1, dtype=np.intp)
    lut[seeds] = np.arange(m)
    region = np.full(graph.n_nodes, -1, dtype=np.intp)
    reached = src >= 0
    region[reached] = lut[src[reached]]
    fwd = graph.forward
    rv = region[fwd]  # fwd == -1 reads a wrong entry, masked next
    cross = (fwd >= 0) & (rv != region[:, None]) & (rv >= 0) & (region[:, None] >= 0)
    ui, k = np.nonzero(cross)
    if ui.size == 0:
        return csr_matrix((m, m))
    a, b = region[ui], rv[ui, k]
    key = np.minimum(a, b) * m + np.maximum(a, b)
    length = dist[ui] + graph.forward_w[k] + dist[fwd[ui, k]]
    order = np.argsort(key, kind="stable")
    key, length = key[order], length[order]
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    key, length = key[starts], np.minimum.reduceat(length, starts)
    ia, ib = key // m, key % m
    return csr_matrix(
        (np.concatenate([length, length]), (np.concatenate([ia, ib]), np.concatenate([ib, ia]))),
        shape=(m, m),
    )


def pairwise_seeds(
    graph: GridGraph,
    nodes: IntArray,
    seed_spacing_m: float,
    corners: bool,
    corner_spacing_m: float = 0.0,
) -> IntArray:
    """The seeds of the pairwise pass: the nodes, a lattice every ``seed_spacing_m`` (0:
    none) and the corner nodes, at most one per ``corner_spacing_m`` square (the
    staircase of a slanted edge has a corner at every step)."""
    extra = [lattice_nodes(graph, seed_spacing_m)] if seed_spacing_m > 0 else []
    if corners:
        c = corner_nodes(graph)
        step = max(1, round(corner_spacing_m / graph.info.resolution_m))
        if step > 1 and c.size:
            rc = graph.rc[c] // step
            _, first = np.unique(rc[:, 0] * (graph.info.cols + 1) + rc[:, 1], return_index=True)
            c = c[first]
        extra.append(c)
    return np.unique(np.concatenate([nodes[nodes >= 0], *extra]))


def voronoi_pairwise(
    graph: GridGraph,
    nodes: IntArray,
    seed_spacing_m: float = 0.6,
    corners: bool = True,
    corner_spacing_m: float = 0.2,
) -> FloatArray:
    """The approximation D'(i, j) of the module docstring between the nodes (-1: not on
    the graph, inf to everything else; 0 between entries on the same node)."""
    k = nodes.shape[0]
    out = np.full((k, k), np.inf)
    np.fill_diagonal(out, 0.0)
    on = np.flatnonzero(nodes >= 0)
    if on.size == 0 or graph.n_nodes == 0:
        return out
    seeds = pairwise_seeds(graph, nodes, seed_spacing_m, corners, corner_spacing_m)
    dual = voronoi_dual(graph, seeds)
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
