"""Loop subdivision as pbrt does it, for targets that have no subdivision shape.

`loop_subdivide` follows pbrt-v4 src/pbrt/util/loopsubdiv.cpp (pbrt-v3
src/shapes/loopsubdiv.cpp is the same algorithm; rs_pbrt ports it), with the
mesh held as numpy half-edges instead of pbrt's linked faces. Half-edge
``h = 3*f + k`` runs from corner k of face f to corner k+1.

What pbrt computes, and so what this computes:
- a vertex is on the boundary when one of its edges has a single face; its
  valence is its number of distinct neighbours (pbrt: faces + 1 on the
  boundary);
- even (old) vertices: interior ``(1 - n*beta) p + beta * sum(ring)``, with
  ``beta = 3/16`` for valence 3 and ``3/(8n)`` otherwise (1/16 at valence 6,
  pbrt's "regular" case, is the same number); boundary ``3/4 p + 1/8`` of its
  two boundary neighbours (interior neighbours do not count);
- odd (edge) vertices: interior ``3/8 (a + b) + 1/8 (c + d)``, c and d the
  vertices opposite the edge; boundary edges their midpoint;
- each face splits into (c0, e01, e20), (e01, c1, e12), (e20, e12, c2),
  (e01, e12, e20), in that order; new vertices are the old ones (same
  index) followed by one per edge in order of first use, as pbrt numbers them;
- after the last level every vertex moves to its limit position: boundary
  ``3/5 p + 1/5`` of its boundary neighbours, interior the one-ring rule with
  ``gamma = 1 / (n + 3/(8 beta))``; level 0 still does this;
- the normal of each vertex is ``cross(S, T)`` of pbrt's limit tangents, from
  the one-ring of LIMIT positions in pbrt's ring order (interior: following
  `nextFace`, clockwise seen from the side the faces wind counter-clockwise
  about; boundary: from the far end of the fan back). pbrt does not
  normalise them and interpolates them unnormalised across each triangle, so
  they are returned as pbrt computes them. For a consistently wound mesh they
  point AWAY from the winding normal ``cross(p1 - p0, p2 - p0)``; pbrt then
  turns each triangle's geometric normal to the side of the interpolated N
  (pbrt-v4 shapes.h Triangle: ``n = FaceForward(n, ns)``), so that side is
  the one that emits; `ReverseOrientation` negates N (util/mesh.cpp).

rs_pbrt 0.9.12 (a pbrt-v3 port) gets the positions right but its normals all
zero (its shapes/loopsubdiv.rs fills a copy of the ring for the tangents), so
it shades pbrt's loopsubdiv faceted: a reference for positions only
(tests/test_subdivide.py).

pbrt's loopsubdiv takes only P and indices: uvs, normals and the other arrays
of the control mesh are not used (`dropped_arrays` names them).

Input pbrt cannot subdivide is refused with `SubdivisionError`: a face that
repeats a vertex (pbrt's `vnum` stops with "basic logic error"), an edge run
twice in one direction (more than two faces, or two faces wound against each
other: pbrt pairs them anyway and its walks around the vertex read the wrong
faces or do not end), a vertex whose faces are not one fan (pbrt's result then
depends on which face lists the vertex last). Vertices no face uses make pbrt
crash (a null `startFace`); they cannot change the surface, so they are
removed instead (`subdivide_surfaces` says so).
"""

from __future__ import annotations


import numpy as np

from ..diagnostics import Diagnostics
from ..scene import shapes as S
from ..scene.scene import Scene


class SubdivisionError(ValueError):
    """A control mesh pbrt's Loop subdivision cannot take; the message says why."""


def _beta(valence: np.ndarray) -> np.ndarray:
    # loopsubdiv.cpp beta(): 3/16 at valence 3, else 3/(8n)
    n = valence.astype(np.float64)
    return np.where(valence == 3, 3.0 / 16.0, 3.0 / (8.0 * np.maximum(n, 1.0)))


def _gamma(valence: np.ndarray) -> np.ndarray:
    # loopsubdiv.cpp loopGamma(): 1 / (n + 3/(8 beta))
    return 1.0 / (valence + 3.0 / (8.0 * _beta(valence)))


def _twins(origin: np.ndarray, dest: np.ndarray, n_vertices: int) -> np.ndarray:
    """The opposite half-edge of each half-edge (-1 when none) of a mesh in
    which no directed edge repeats (`check_manifold`)."""
    key = np.minimum(origin, dest) * np.int64(n_vertices) + np.maximum(origin, dest)
    by_key = np.argsort(key, kind="stable")  # the two half-edges of an edge end up side by side
    sorted_key = key[by_key]
    twin = np.full(len(key), -1, dtype=np.int64)
    pair = np.nonzero(sorted_key[1:] == sorted_key[:-1])[0]
    a, b = by_key[pair], by_key[pair + 1]
    twin[a], twin[b] = b, a
    return twin


class Topology:
    """Edges and half-edge adjacency of a manifold triangle mesh.

    `twin[h]` is the opposite half-edge, -1 on the boundary (found by sorting
    for the control mesh, `refine` derives it for the next level);
    `edges` (E, 2) vertex pairs numbered in order of first use by the
    half-edges, as pbrt numbers its new edge vertices; `edge_of[h]` the edge
    of half-edge h; `valence[v]` distinct neighbours; `boundary[v]`.
    """

    def __init__(self, faces: np.ndarray, n_vertices: int, twin: np.ndarray | None = None):
        self.origin = faces.reshape(-1)
        self.dest = faces[:, [1, 2, 0]].reshape(-1)
        self.twin = _twins(self.origin, self.dest, n_vertices) if twin is None else twin
        h = np.arange(len(self.origin))
        first_use = (self.twin < 0) | (self.twin > h)
        number = np.cumsum(first_use) - 1
        self.edge_of = np.where(first_use, number, number[self.twin])
        self.first_half = np.nonzero(first_use)[0]  # of each edge
        self.edges = np.stack([self.origin[self.first_half], self.dest[self.first_half]], axis=1)
        self.edge_boundary = self.twin[self.first_half] < 0
        self.valence = np.bincount(self.edges.reshape(-1), minlength=n_vertices)
        self.boundary = np.zeros(n_vertices, dtype=bool)
        self.boundary[self.edges[self.edge_boundary].reshape(-1)] = True

    @staticmethod
    def next_h(h: np.ndarray) -> np.ndarray:
        return h - h % 3 + (h + 1) % 3

    @staticmethod
    def prev_h(h: np.ndarray) -> np.ndarray:
        return h - h % 3 + (h + 2) % 3

    def neighbour_sums(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per vertex: the sum of all its neighbours, and of its boundary
        neighbours (two for a boundary vertex of a manifold mesh)."""
        n = len(p)
        ends = np.concatenate([self.edges[:, 0], self.edges[:, 1]])
        others = np.concatenate([self.edges[:, 1], self.edges[:, 0]])
        eb = np.concatenate([self.edge_boundary, self.edge_boundary])
        ring = np.empty((n, 3))
        bring = np.zeros((n, 3))
        for c in range(3):
            coord = np.ascontiguousarray(p[:, c])
            ring[:, c] = np.bincount(ends, coord[others], n)
            if eb.any():
                bring[:, c] = np.bincount(ends[eb], coord[others[eb]], n)
        return ring, bring

    def rings(self, boundary: bool):
        """pbrt's `SDVertex::oneRing` of the interior (or boundary) vertices,
        one valence n at a time: yields (vertices, R), R (k, n) the ring's
        vertex indices in pbrt's order. Interior: from any outgoing half-edge
        h, ring vertex dest(h), then ``next(twin(h))`` (pbrt's `nextFace`).
        Boundary: ring 0 is dest of the outgoing boundary half-edge (the end
        pbrt walks to first), then back through `prevFace`: ring vertex
        origin(prev(h)), next half-edge ``twin(prev(h))``."""
        n_vertices = len(self.valence)
        corners = np.arange(len(self.origin)).reshape(-1, 3)
        start = np.full(n_vertices, -1, dtype=np.int64)
        if boundary:
            bh = np.nonzero(self.twin < 0)[0]
            start[self.origin[bh]] = bh
            prev_h = corners[:, [2, 0, 1]].reshape(-1)
        else:
            start[self.origin] = np.arange(len(self.origin))
            around = corners[:, [1, 2, 0]].reshape(-1)[self.twin]  # next(twin(h)); unused on the boundary
        chosen = np.nonzero((self.boundary == boundary) & (self.valence > 0))[0]
        by_valence = chosen[np.argsort(self.valence[chosen], kind="stable")]
        valences, counts = np.unique(self.valence[by_valence], return_counts=True)
        for n, verts in zip(valences, np.split(by_valence, np.cumsum(counts)[:-1])):
            cur = start[verts]
            ring = np.empty((len(verts), n), dtype=np.int64)
            ring[:, 0] = self.dest[cur]
            for j in range(1, n):
                if boundary:
                    ph = prev_h[cur]
                    ring[:, j] = self.origin[ph]
                    cur = self.twin[ph]
                else:
                    cur = around[cur]
                    ring[:, j] = self.dest[cur]
            yield verts, ring


def check_manifold(faces: np.ndarray, n_vertices: int) -> None:
    """Refuse what pbrt's pointer walks cannot take (see the module doc)."""
    bad = np.nonzero((faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 2] == faces[:, 0]))[0]
    if len(bad):
        raise SubdivisionError(f"face {bad[0]} ({' '.join(map(str, faces[bad[0]]))}) uses a vertex twice")
    origin = faces.reshape(-1)
    dest = faces[:, [1, 2, 0]].reshape(-1)
    directed = origin * np.int64(n_vertices) + dest
    uniq, counts = np.unique(directed, return_counts=True)
    if len(uniq) and counts.max() > 1:
        k = uniq[np.argmax(counts > 1)]
        a, b = divmod(int(k), n_vertices)
        raise SubdivisionError(f"edge {a}-{b} is used twice in the same direction (more than two faces meet "
                               "there, or two faces are wound against each other)")
    # One fan per vertex: walking around it (as `rings` does) from its start
    # half-edge must visit every face that uses it.
    topo = Topology(faces, n_vertices)
    faces_at = np.bincount(origin, minlength=n_vertices)
    n_faces_walked = np.zeros(n_vertices, dtype=np.int64)
    out_any = np.full(n_vertices, -1, dtype=np.int64)
    out_any[origin] = np.arange(len(origin))
    boundary_out = np.bincount(origin[topo.twin < 0], minlength=n_vertices)
    start = out_any.copy()
    bh = np.nonzero(topo.twin < 0)[0]
    start[origin[bh]] = bh
    verts = np.nonzero(faces_at > 0)[0]
    cur = start[verts]
    first = cur.copy()
    is_b = topo.boundary[verts]
    for _ in range(int(faces_at.max(initial=0))):
        if not len(verts):
            break
        n_faces_walked[verts] += 1
        nxt = np.where(is_b, topo.twin[topo.prev_h(cur)], -1)
        inner = ~is_b
        nxt[inner] = topo.next_h(topo.twin[cur[inner]])
        going = (nxt >= 0) & (nxt != first)
        verts, cur, first, is_b = verts[going], nxt[going], first[going], is_b[going]
    split = np.nonzero((n_faces_walked != faces_at) | (boundary_out > 1))[0]
    if len(split):
        raise SubdivisionError(f"the faces around vertex {split[0]} are not one fan (the surface touches "
                               "itself there)")


def _limit_normals(p: np.ndarray, topo: Topology) -> np.ndarray:
    """pbrt's limit tangents S, T and normal cross(S, T) per vertex, from the
    one-ring of limit positions `p`. Ring points are taken relative to the
    vertex: each of pbrt's weight sets sums to zero, so this is pbrt's value
    with less rounding."""
    normals = np.zeros_like(p)
    for verts, ring in topo.rings(boundary=False):
        n = ring.shape[1]
        r = np.take(p, ring, axis=0) - p[verts][:, None, :]
        angle = 2 * np.pi * np.arange(n) / n
        S = np.einsum("kjc,j->kc", r, np.cos(angle))
        T = np.einsum("kjc,j->kc", r, np.sin(angle))
        normals[verts] = np.cross(S, T)
    for verts, ring in topo.rings(boundary=True):
        n = ring.shape[1]
        r = np.take(p, ring, axis=0) - p[verts][:, None, :]
        S = r[:, -1] - r[:, 0]
        if n == 2:
            T = r[:, 0] + r[:, 1]                                       # r0 + r1 - 2p
        elif n == 3:
            T = r[:, 1]                                                 # r1 - p
        elif n == 4:  # regular
            T = -r[:, 0] + 2 * r[:, 1] + 2 * r[:, 2] - r[:, 3]          # ... - 2p
        else:
            theta = np.pi / (n - 1)
            w = (2 * np.cos(theta) - 2) * np.sin(np.arange(n) * theta)
            w[0] = w[-1] = np.sin(theta)
            T = -np.einsum("kjc,j->kc", r, w)
        normals[verts] = np.cross(S, T)
    return normals


def dropped_arrays(mesh: S.MeshData) -> list[str]:
    """The arrays of a control mesh that pbrt's loopsubdiv does not use."""
    return [name for name in ("uvs", "normals", "tangents", "face_ids") if getattr(mesh, name) is not None]


def loop_subdivide(mesh: S.MeshData, levels: int) -> S.MeshData:
    """The triangle mesh pbrt renders for ``Shape "loopsubdiv"`` with this
    control mesh and `levels`: limit positions, pbrt's (unnormalised) limit
    normals, 4^levels triangles per control face. Raises SubdivisionError on
    input pbrt cannot subdivide; vertices no face uses are left out."""
    p = np.asarray(mesh.positions, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(mesh.indices, dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raise SubdivisionError("the control mesh has no faces")
    if faces.min() < 0 or faces.max() >= len(p):
        raise SubdivisionError(f"a vertex index is outside 0..{len(p) - 1}")
    used = np.zeros(len(p), dtype=bool)
    used[faces.reshape(-1)] = True
    if not used.all():
        new_index = np.cumsum(used) - 1
        p, faces = p[used], new_index[faces]
    check_manifold(faces, len(p))
    topo = Topology(faces, len(p))
    for _ in range(max(0, int(levels))):
        p, faces, twin = refine(p, faces, topo)
        topo = Topology(faces, len(p), twin)
    ring, bring = topo.neighbour_sums(p)
    val = topo.valence[:, None].astype(np.float64)
    g = _gamma(topo.valence)[:, None]
    limit = np.where(topo.boundary[:, None], 0.6 * p + 0.2 * bring, (1 - val * g) * p + g * ring)
    normals = _limit_normals(limit, topo)
    return S.MeshData(positions=limit, indices=faces.astype(np.int32) if len(limit) < 2**31 else faces,
                      normals=normals)


# The child faces of face f are 4f .. 4f+3, so the half-edges of f's
# children are 12f .. 12f+11. Parent half-edge 3f+k (corner k to k+1) splits
# into child half-edges 12f + _FIRST_HALF[k] (corner k to the edge vertex)
# and 12f + _SECOND_HALF[k] (edge vertex to corner k+1); the middle face
# (child 3) pairs with the three corner children.
_FIRST_HALF = np.array([0, 4, 8])
_SECOND_HALF = np.array([3, 7, 2])
_INNER_PAIRS = np.array([[1, 11], [5, 9], [6, 10]])


def refine(p: np.ndarray, faces: np.ndarray, topo: Topology) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One level of Loop's rules (pbrt's even/odd vertex and face split):
    the new positions, faces and twin half-edges."""
    n, m = len(p), len(faces)
    ring, bring = topo.neighbour_sums(p)
    val = topo.valence[:, None].astype(np.float64)
    beta = _beta(topo.valence)[:, None]
    even = np.where(topo.boundary[:, None], 0.75 * p + 0.125 * bring, (1 - val * beta) * p + beta * ring)
    # odd vertices: the two vertices opposite each interior edge
    opposite = faces[:, [2, 0, 1]].reshape(-1)  # the corner of h's face not on half-edge h
    first = topo.first_half
    other = np.where(topo.edge_boundary, first, topo.twin[first])  # boundary: not used
    opp_sum = np.take(p, opposite[first], axis=0) + np.take(p, opposite[other], axis=0)
    a, b = np.take(p, topo.edges[:, 0], axis=0), np.take(p, topo.edges[:, 1], axis=0)
    eb = topo.edge_boundary[:, None]
    odd = np.where(eb, 0.5 * (a + b), 0.375 * (a + b) + 0.125 * opp_sum)
    e = (n + topo.edge_of).reshape(m, 3)  # e[:, 0] = e01, e[:, 1] = e12, e[:, 2] = e20
    c0, c1, c2 = faces[:, 0], faces[:, 1], faces[:, 2]
    e01, e12, e20 = e[:, 0], e[:, 1], e[:, 2]
    children = np.stack([
        np.stack([c0, e01, e20], 1), np.stack([e01, c1, e12], 1),
        np.stack([e20, e12, c2], 1), np.stack([e01, e12, e20], 1)], axis=1)
    twin = np.full(12 * m, -1, dtype=np.int64)
    base = 12 * np.arange(m)[:, None]
    inner = base[:, :, None] + _INNER_PAIRS[None]  # (m, 3, 2)
    twin[inner[..., 0]], twin[inner[..., 1]] = inner[..., 1], inner[..., 0]
    t = topo.twin.reshape(m, 3)
    across = t >= 0
    tf, tk = t // 3, t % 3  # the neighbour's face and corner
    first, second = base + _FIRST_HALF, base + _SECOND_HALF
    twin[first[across]] = 12 * tf[across] + _SECOND_HALF[tk[across]]
    twin[second[across]] = 12 * tf[across] + _FIRST_HALF[tk[across]]
    return np.concatenate([even, odd]), children.reshape(4 * m, 3), twin


# Targets that have no Loop subdivision shape (pbrt-v3/v4 and LuxRender v1
# keep `loopsubdiv`). LuxCore's `subdiv` shape refines with OpenSubdiv's
# Loop scheme (LuxCore src/slg/shapes/subdiv.cpp, Sdc::SCHEME_LOOP), without
# pbrt's limit positions and normals, so LuxCore gets pbrt's triangles too.
TARGETS = ("mitsuba-0.6", "mitsuba-3", "luxcore", "tungsten")


def subdivide_surfaces(scene: Scene, target: str, diagnostics: Diagnostics) -> Scene:
    """For a target in `TARGETS`: the scene (a shallow copy, the input is
    not changed) with each `SubdivisionSurface` replaced by the
    `TriangleMesh` pbrt renders for it, with the same transform, material,
    emission, media, name and orientation. A control mesh used by several
    shapes (or by the shapes of an instanced group) is subdivided once per
    level count, and the shapes share the result. A control mesh pbrt cannot
    subdivide is written as it is, with a warning."""
    if target not in TARGETS or not any(isinstance(s, S.SubdivisionSurface) for s in scene.all_shapes()):
        return scene
    from .meshes import as_triangle_mesh, map_shapes, mesh_key
    done: dict[tuple, S.MeshData | SubdivisionError] = {}

    def convert(shape: S.Shape) -> S.Shape:
        if not isinstance(shape, S.SubdivisionSurface):
            return shape
        what = (f"shape '{shape.name}'" if shape.name
                else f"a loopsubdiv shape ({len(shape.mesh.positions)} control points, "
                     f"{len(shape.mesh.indices)} faces)")
        key = (mesh_key(shape.mesh), shape.levels)
        first = key not in done
        if first:
            try:
                done[key] = _subdivide_and_report(shape.mesh, shape.levels, what, target, diagnostics)
            except SubdivisionError as e:
                done[key] = e
        mesh = done[key]
        if isinstance(mesh, SubdivisionError):
            if first:
                diagnostics.add("approximated", f"{what}: its control mesh is written unsubdivided: pbrt cannot "
                                f"Loop-subdivide it ({mesh})", formats=(target,))
            mesh = shape.mesh
        return as_triangle_mesh(shape, mesh)

    return map_shapes(scene, convert)


def _subdivide_and_report(mesh: S.MeshData, levels: int, what: str, target: str,
                          diagnostics: Diagnostics) -> S.MeshData:
    """`loop_subdivide`, with a note of the result and what it left out."""
    formats = (target,)
    unused = len(mesh.positions) - len(np.unique(np.asarray(mesh.indices).reshape(-1)))
    result = loop_subdivide(mesh, levels)
    dropped = dropped_arrays(mesh)
    if dropped:
        diagnostics.add("dropped", f"{what}: the control mesh's {', '.join(dropped)} are not used by pbrt's Loop "
                        "subdivision and are not in the subdivided mesh", formats=formats)
    if unused:
        diagnostics.add("dropped", f"{what}: {unused} control vertices that no face uses were left out (they "
                        "do not change the surface; pbrt would crash on them)", severity="note", formats=formats)
    diagnostics.add("asset", f"{what}: subdivided {levels} level{'s' if levels != 1 else ''} as pbrt does: "
                    f"{len(result.indices)} triangles", severity="note", formats=formats)
    return result
