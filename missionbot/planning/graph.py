"""A visibility graph in the free space of the axle centre (the footprint's region shrunk by a
radius), with Dijkstra between terminals."""
from __future__ import annotations

import heapq
import math

import numpy as np
import shapely
from shapely.geometry import LineString, Point

NEIGHBOURS = 24  # each vertex is tried against this many nearest others (keeps 200-plot fields fast)


class VisibilityGraph:
    def __init__(self, region, radius: float, simplify_m: float = 0.05):
        self.space = region.buffer(-radius, quad_segs=2).simplify(simplify_m) if radius > 0 else region
        self.check = region.buffer(-(radius - 0.02), quad_segs=2) if radius > 0.02 else region
        shapely.prepare(self.check)
        nodes = []
        for poly in getattr(self.space, "geoms", [self.space]):
            if poly.is_empty or poly.geom_type != "Polygon":
                continue
            for ring in [poly.exterior, *poly.interiors]:
                nodes.extend(list(ring.coords)[:-1])
        self.nodes = np.array(nodes, dtype=float).reshape(-1, 2)
        self.edges: list[dict[int, float]] = [dict() for _ in range(len(self.nodes))]
        if len(self.nodes) > 1:
            self._connect()

    def visible(self, a, b, check=None) -> bool:
        return bool((check if check is not None else self.check).covers(LineString([a, b])))

    def _connect(self) -> None:
        pts = self.nodes
        d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
        k = min(NEIGHBOURS, len(pts) - 1)
        near = np.argsort(d, axis=1)[:, 1:k + 1]
        pairs = {(min(i, int(j)), max(i, int(j))) for i in range(len(pts)) for j in near[i]}
        pairs = sorted(pairs)
        lines = shapely.linestrings([[pts[i], pts[j]] for i, j in pairs])
        ok = shapely.covers(self.check, lines)
        for (i, j), good in zip(pairs, ok):
            if good:
                self.edges[i][j] = self.edges[j][i] = float(d[i, j])

    def inside(self, p, check=None) -> bool:
        return bool((check if check is not None else self.check).covers(Point(p)))

    def _links(self, p, check=None) -> dict[int, float]:
        if not len(self.nodes):
            return {}
        lines = shapely.linestrings([[p, q] for q in self.nodes])
        ok = shapely.covers(check if check is not None else self.check, lines)
        return {i: float(math.hypot(*(self.nodes[i] - p))) for i in np.flatnonzero(ok)}

    def path(self, a, b, check=None) -> list[tuple[float, float]] | None:
        """Shortest polyline a → b (both included), or None. ``check``: a looser region for the links of
        a and b (a leg's own plots open); the graph's own edges hold in every leg."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        if self.visible(a, b, check):
            return [tuple(a), tuple(b)]
        if not (self.inside(a, check) and self.inside(b, check)):
            return None
        start, goal = self._links(a, check), self._links(b, check)
        if not start or not goal:
            return None
        dist = {i: c for i, c in start.items()}
        prev: dict[int, int] = {}
        heap = [(c, i) for i, c in start.items()]
        heapq.heapify(heap)
        best, best_end = math.inf, None
        done = set()
        while heap:
            c, i = heapq.heappop(heap)
            if i in done or c > dist.get(i, math.inf):
                continue
            done.add(i)
            if c >= best:
                break
            if i in goal and c + goal[i] < best:
                best, best_end = c + goal[i], i
            for j, w in self.edges[i].items():
                if c + w < dist.get(j, math.inf):
                    dist[j], prev[j] = c + w, i
                    heapq.heappush(heap, (c + w, j))
        if best_end is None:
            return None
        chain = [best_end]
        while chain[-1] in prev:
            chain.append(prev[chain[-1]])
        return [tuple(a)] + [tuple(self.nodes[i]) for i in reversed(chain)] + [tuple(b)]

    def nearest_inside(self, p) -> tuple[tuple[float, float], float]:
        """``p`` itself where it is in the graph's space, else the nearest point in it and the distance."""
        from shapely.ops import nearest_points

        if self.inside(p) or self.space.is_empty:
            return (float(p[0]), float(p[1])), 0.0
        q = nearest_points(self.space.buffer(-0.01), Point(p))[0]
        return (q.x, q.y), float(Point(p).distance(q))

    def _dijkstra(self, start: dict[int, float]) -> np.ndarray:
        dist = np.full(len(self.nodes), math.inf)
        heap = [(c, i) for i, c in start.items()]
        for c, i in heap:
            dist[i] = c
        heapq.heapify(heap)
        while heap:
            c, i = heapq.heappop(heap)
            if c > dist[i]:
                continue
            for j, w in self.edges[i].items():
                if c + w < dist[j]:
                    dist[j] = c + w
                    heapq.heappush(heap, (c + w, j))
        return dist

    def matrix(self, points) -> np.ndarray:
        """Path lengths between every pair of points (inf where none)."""
        pts = np.asarray(points, float).reshape(-1, 2)
        n, v = len(pts), len(self.nodes)
        links = np.full((n, v), math.inf)
        for i, p in enumerate(pts):
            if self.inside(p):
                for k, c in self._links(p).items():
                    links[i, k] = c
        out = np.full((n, n), math.inf)
        pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
        if pairs:
            direct = shapely.covers(self.check, shapely.linestrings([[pts[i], pts[j]] for i, j in pairs]))
            for (i, j), ok in zip(pairs, direct):
                if ok:
                    out[i, j] = out[j, i] = float(math.hypot(*(pts[i] - pts[j])))
        for i in range(n):
            if v and np.isfinite(links[i]).any():
                dist = self._dijkstra({int(k): float(links[i, k]) for k in np.flatnonzero(np.isfinite(links[i]))})
                out[i] = np.minimum(out[i], np.min(dist[None, :] + links, axis=1))
            out[i, i] = 0.0
        return np.minimum(out, out.T)
