"""How far apart a user mesh's pieces and rims are: the gaps between the pieces of a compound mesh (which touch, as
a convex decomposition's parts do, or stand apart) and the openings of its boundary loops (a real hole, or a seam
between panels), each measured against a contact tolerance (docs/robustness.md, "Compound meshes and soups")."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree
from scipy.spatial import cKDTree

# Surface samples per piece: a gap is measured to within the sample spacing, which this cap coarsens beyond about
# 0.1 m^2 of surface (3 mm for a 225 mm object's 2.25 mm tolerance); the remesh then decides (docs/robustness.md).
MAX_SAMPLES = 20000


def surface_samples(mesh: trimesh.Trimesh, spacing: float, seed: int = 0) -> np.ndarray:
    """The vertices and seeded random surface points about `spacing` apart (at most `MAX_SAMPLES`)."""
    count = int(min(MAX_SAMPLES, max(64, np.ceil(2 * mesh.area / spacing**2))))
    points, _ = trimesh.sample.sample_surface(mesh, count, seed=seed)
    return np.vstack([mesh.vertices, points])


def piece_gaps(pieces: list[trimesh.Trimesh], spacing: float, reach: float | None = None) -> np.ndarray:
    """Symmetric matrix of the smallest surface-to-surface distance (m) between every two pieces (0 diagonal),
    exact (to the sample spacing) up to `reach` (default 4 x `spacing`) and beyond it a lower bound (the boxes'
    distance, or `reach`): only samples within `reach` of the other piece's box are compared."""
    reach = 4 * spacing if reach is None else reach
    samples = [surface_samples(p, spacing, seed=i) for i, p in enumerate(pieces)]
    lo = np.array([p.bounds[0] for p in pieces])
    hi = np.array([p.bounds[1] for p in pieces])
    box = np.linalg.norm(np.maximum(0, np.maximum(lo[:, None] - hi[None], lo[None] - hi[:, None])), axis=2)
    gaps = box.copy()
    trees: dict[int, cKDTree] = {}
    for i, j in zip(*np.nonzero(np.triu(box <= reach, 1)), strict=True):
        near = samples[i][np.all((samples[i] >= lo[j] - reach) & (samples[i] <= hi[j] + reach), axis=1)]
        if len(near):
            tree = trees.setdefault(j, cKDTree(samples[j]))
            gap = float(tree.query(near, k=1, distance_upper_bound=reach)[0].min())
        else:
            gap = np.inf
        gaps[i, j] = gaps[j, i] = max(box[i, j], min(gap, reach))
    return gaps


def contact_groups(gaps: np.ndarray, tolerance: float) -> np.ndarray:
    """Label per piece: pieces joined by gaps within `tolerance` (directly or through others) share a label."""
    return connected_components(csr_matrix(gaps <= tolerance), directed=False)[1]


def weld_gap(gaps: np.ndarray) -> float:
    """The widest gap a weld of these pieces must bridge: the largest edge of their minimum spanning tree."""
    if len(gaps) < 2:
        return 0.0
    tree = minimum_spanning_tree(csr_matrix(gaps + 1e-12 * (1 - np.eye(len(gaps)))))  # a zero gap is an edge too
    return float(tree.data.max())


def boundary_loops(mesh: trimesh.Trimesh) -> tuple[np.ndarray, list[np.ndarray]]:
    """The boundary edges (vertex pairs of edges with one face) and, per loop, the indices of its edges: a
    connected rim, or one cycle of a rim network (panels meeting at a corner)."""
    import networkx as nx

    uniq, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    boundary = uniq[counts == 1]
    if len(boundary) == 0:
        return boundary, []
    index = {tuple(e): k for k, e in enumerate(boundary)}
    graph = nx.Graph([tuple(e) for e in boundary])
    loops = []
    for comp in nx.connected_components(graph):
        if len(comp) < 3:  # a stray edge of a non-manifold fan, not a rim
            continue
        sub = graph.subgraph(comp)
        cycles = [comp] if max(d for _, d in sub.degree) <= 2 else None
        if cycles is None:
            cycles = nx.cycle_basis(sub) or [comp]
            edges = [[index[tuple(sorted((c[k], c[(k + 1) % len(c)])))] for k in range(len(c))] for c in cycles]
        else:
            edges = [[index[tuple(sorted(e))] for e in sub.edges]]
        loops += [np.asarray(e) for e in edges]
    return boundary, loops


def circle_diameter(points: np.ndarray) -> float:
    """Diameter of a loop's best-fit circle: in the loop's best-fit plane, twice the mean distance to its centroid."""
    centred = points - points.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    flat = centred @ vt[:2].T
    return float(2 * np.linalg.norm(flat, axis=1).mean())


def boundary_openings(mesh: trimesh.Trimesh, tolerance: float, seam_share: float = 0.9) -> list[tuple[float, bool]]:
    """(width m, is a seam) per boundary loop. A loop whose rim runs, for at least `seam_share` of its length,
    within `tolerance` of another loop's rim is a seam (panels that do not share vertices), reported as `tolerance`
    wide (the bound its gap is under).
    Any other loop is a hole, as wide as its best-fit circle: one opening's width, never a seam network's extent."""
    boundary, loops = boundary_loops(mesh)
    if not loops:
        return []
    v = mesh.vertices
    spacing = tolerance / 2
    a, b = v[boundary[:, 0]], v[boundary[:, 1]]
    steps = np.maximum(1, np.ceil(np.linalg.norm(b - a, axis=1) / spacing).astype(int))
    edge_of = np.repeat(np.arange(len(boundary)), steps)
    t = np.concatenate([np.arange(n) / n for n in steps])
    points = a[edge_of] + t[:, None] * (b - a)[edge_of]
    loop_of = np.full(len(boundary), -1)
    for k, edges in enumerate(loops):
        loop_of[edges] = k  # an edge of two cycles of a network: its last; the other cycle sees it at distance 0
    label = loop_of[edge_of]
    pairs = cKDTree(points).query_pairs(tolerance, output_type="ndarray")
    cross = pairs[label[pairs[:, 0]] != label[pairs[:, 1]]]
    near = np.zeros(len(points), bool)
    near[cross.ravel()] = True
    out = []
    for edges in loops:
        mine = np.isin(edge_of, edges)
        seam = near[mine].mean() >= seam_share
        rim = np.unique(boundary[edges].ravel())
        out.append((tolerance if seam else circle_diameter(v[rim]), bool(seam)))
    return out


def cap_openings(mesh: trimesh.Trimesh, tolerance: float, flatness: float = 0.1) -> tuple[trimesh.Trimesh, list[float]]:
    """Each hole (a boundary loop that is not a seam, `boundary_openings`) closed by its cap, a fan of triangles
    from the rim's centroid wound against the rim's faces, when the rim is flat (out of its best-fit plane by at
    most `flatness` of its diameter: a kettle's open top, a knob's open back). Returns the mesh and the capped
    widths (m); a hole whose rim is not flat is left for the caller to judge."""
    import networkx as nx

    boundary, loops = boundary_loops(mesh)
    openings = boundary_openings(mesh, tolerance)
    directed = {tuple(e) for e in mesh.edges}  # (a, b) for every face's edge a -> b
    verts, faces, widths = [mesh.vertices], [mesh.faces], []
    n = len(mesh.vertices)
    for edges, (width, seam) in zip(loops, openings, strict=True):
        if seam:
            continue
        cycle = nx.cycle_basis(nx.Graph([tuple(e) for e in boundary[edges]]))
        if len(cycle) != 1:
            continue
        ring = np.asarray(cycle[0])
        pts = mesh.vertices[ring]
        centred = pts - pts.mean(axis=0)
        off = np.abs(centred @ np.linalg.svd(centred, full_matrices=False)[2][2])
        if off.max() > flatness * width:
            continue
        nxt = np.roll(ring, -1)
        forward = sum((int(a), int(b)) in directed for a, b in zip(ring, nxt, strict=True))
        a, b = (nxt, ring) if forward >= len(ring) / 2 else (ring, nxt)
        faces.append(np.column_stack([a, b, np.full(len(ring), n)]))
        verts.append(pts.mean(axis=0)[None])
        n += 1
        widths.append(width)
    capped = trimesh.Trimesh(np.vstack(verts), np.vstack(faces), process=False)
    return capped, widths
