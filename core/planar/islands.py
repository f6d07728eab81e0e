"""Compatible triangulation of two shapes made of several islands with holes (paper §3.1,
extended from one simple polygon to the outlines of a curve or text object).

Pipeline of :func:`compatible_islands`:

1. classify each shape's closed outlines into islands (outer outline + holes) by containment
   (:mod:`core.planar.island_pairing`);
2. pair islands and holes between the shapes by normalised position and area, or in input order;
3. boundary correspondence of every paired outline (:func:`core.planar.contours.match_contours`);
4. per island, compatible cuts (straight, or bent once) from every hole to the outline
   (:mod:`core.planar.hole_cuts`),
   giving simple pieces with identical vertex sequences in both shapes;
5. compatible triangulation of every piece (:func:`core.planar.compatible.compatible_triangulation`),
   the pieces of all islands side by side in threads (:mod:`core.planar.piece_threads`);
6. where the default morph of the whole mesh would flip (few-crossing pieces), more builds of the
   islands that flip (other seeds, then plain), kept where it flips fewer
   (:mod:`core.planar.island_flips`);
7. weld the pieces of all islands into ONE mesh (:mod:`core.planar.weld`) and check it: every
   triangle positive in both shapes, boundary edges exactly the matched outline edges.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import CompatibleOptions, compatible_triangulation, match_contours  # the single-polygon pipeline
from .compatible import uses_compiled
from .hole_cuts import cut_island
from .island_flips import clean_variant, flip_table, keeps_rebuild, least_flips, rebuild_order, variant_flips
from .island_pairing import classify_outlines, pair_islands
from .mesh_measures import boundary_edges, min_triangle_angle, polygon_area, triangle_areas
from .piece_threads import run_jobs
from .weld import weld_pieces

__all__ = ["CompatibleIslands", "IslandInfo", "compatible_islands"]

#: progress fractions reached once every piece is built, and once the flips are checked
_BUILT, _CHECKED = 0.8, 0.85


@dataclass
class IslandInfo:
    """One island of a :class:`CompatibleIslands` mesh.

    ``source_outline`` / ``target_outline``: index of its outer outline in the input lists;
    ``source_holes`` / ``target_holes``: input indices of its holes, paired position by position;
    ``vertices`` / ``triangles``: its ranges in the mesh arrays; ``loops``: mesh vertex ids of its
    boundary loops (outer outline counter-clockwise, then the holes clockwise, in the order of
    ``source_holes``); ``cuts``: (k, 2) mesh ids of the cut end vertices; ``n_pieces``;
    ``stats``: timings (s), the smallest angle (degrees) and ``rebuilt`` (None, or which second
    build the mesh is: "other seed k" or "plain")."""
    source_outline: int
    target_outline: int
    source_holes: list
    target_holes: list
    vertices: slice
    triangles: slice
    loops: list
    cuts: np.ndarray
    n_pieces: int
    stats: dict = field(default_factory=dict)


@dataclass
class CompatibleIslands:
    """One mesh compatible between two multi-outline shapes: ``source_points`` (k, 2),
    ``target_points`` (k, 2), ``triangles`` (m, 3) counter-clockwise in both shapes; islands are
    separate connected components.  ``islands``: per-island :class:`IslandInfo`; ``stats``:
    ``time_total`` and per-stage timings (s), ``min_angle`` (degrees), ``n_vertices`` and
    ``flip_free_variant``: the variant of the default morph (index into
    :data:`.flip_free.VARIANTS`) under which no island flips at t = 0.05 ... 0.95, as the
    islands were checked (None: none, or not checked), for
    ``flip_free_interpolator(..., variant=)``."""
    source_points: np.ndarray
    target_points: np.ndarray
    triangles: np.ndarray
    islands: list
    stats: dict = field(default_factory=dict)

    def min_angle(self):
        """Smallest angle (degrees) over both shapes."""
        return min(min_triangle_angle(self.source_points, self.triangles),
                   min_triangle_angle(self.target_points, self.triangles))

    def boundary_edges(self):
        """(b, 2) directed boundary edges (u, v), the mesh on the left (loop direction)."""
        return boundary_edges(self.triangles)


def _matched_loops(src, tgt, pair, names, options=None):
    """Matched outer outline (counter-clockwise) and holes (clockwise) of an island pair, and
    the island's area in each shape (the coarse alignment compiled where ``options`` compile
    the pieces' kernels)."""
    ls, lt = [], []
    for k, (i, j) in enumerate([(pair.source.outer, pair.target.outer)]
                               + list(zip(pair.source.holes, pair.target.holes))):
        a, b = match_contours(src[i], tgt[j], names=(f"{names[0]} outline {i}", f"{names[1]} outline {j}"),
                              compiled=uses_compiled(options, max(len(src[i]), len(tgt[j]))))
        if k > 0:
            a, b = a[::-1].copy(), b[::-1].copy()
        ls.append(a)
        lt.append(b)
    area_s = abs(sum(polygon_area(p) for p in ls))
    area_t = abs(sum(polygon_area(p) for p in lt))
    return ls, lt, area_s, area_t


def _subdivide(a, b, ha, hb):
    """Split every edge of the matched loops ``a``, ``b`` (n, 2) longer than ``ha`` in ``a`` or
    ``hb`` in ``b`` into equal parts, at the same fractions in both (collinear points: the
    outlines and their correspondence do not change).  The interior size bound of the
    triangulation cannot be met next to boundary edges longer than itself."""
    da, db = np.roll(a, -1, axis=0) - a, np.roll(b, -1, axis=0) - b
    m = np.maximum(np.ceil(np.linalg.norm(da, axis=1) / ha - 1e-9),
                   np.ceil(np.linalg.norm(db, axis=1) / hb - 1e-9)).astype(np.int64)
    m = np.maximum(m, 1)
    edge = np.repeat(np.arange(len(a)), m)
    f = (np.arange(len(edge)) - np.repeat(np.cumsum(m) - m, m)) / np.repeat(m, m)
    return a[edge] + f[:, None] * da[edge], b[edge] + f[:, None] * db[edge]


def _check_mesh(S, G, T, loops, what):
    """Raise unless every triangle is positive in both shapes (above the degeneracy threshold of
    ARAPInterpolator) and the boundary is exactly the loops, up to collinear points on their
    edges (in both shapes).  Returns the boundary loops of the mesh (with such points)."""
    diag2 = float(np.sum(np.ptp(np.vstack([S, G]), axis=0) ** 2))
    for P, nm in ((S, "source"), (G, "target")):
        bad = np.nonzero(triangle_areas(P, T) <= 1e-12 * diag2)[0]
        if len(bad):
            raise RuntimeError(f"{what}: internal error: {len(bad)} triangles are flipped or degenerate in "
                               f"the {nm} shape; please report this shape pair")
    E = boundary_edges(T)
    nxt = np.full(len(S), -1)
    nxt[E[:, 0]] = E[:, 1]
    on_loop = np.zeros(len(S), dtype=bool)
    on_loop[np.concatenate(loops)] = True
    out, covered = [], 0
    for lp in loops:
        seq = [int(lp[0])]
        while len(seq) <= len(E) and nxt[seq[-1]] >= 0 and nxt[seq[-1]] != seq[0]:
            seq.append(int(nxt[seq[-1]]))
        seq = np.array(seq)
        keep = seq[on_loop[seq]]
        extra = np.nonzero(~on_loop[seq])[0]
        ok = nxt[seq[-1]] == seq[0] and np.array_equal(keep, lp)
        if ok and len(extra):              # points inserted on an edge lie on it, in both shapes
            pos = np.cumsum(on_loop[seq]) - 1
            a, b = lp[pos[extra]], lp[(pos[extra] + 1) % len(lp)]
            for P in (S, G):
                d, r = P[b] - P[a], P[seq[extra]] - P[a]
                ok &= bool(np.all(np.abs(d[:, 0] * r[:, 1] - d[:, 1] * r[:, 0]) <= 1e-9 * diag2))
        if not ok:
            raise RuntimeError(f"{what}: internal error: the welded pieces do not have the outlines as "
                               f"their boundary; please report this shape pair")
        covered += len(seq)
        out.append(seq)
    if covered != len(E):
        raise RuntimeError(f"{what}: internal error: the welded pieces have {len(E) - covered} boundary "
                           f"edges off the outlines (a crack along a cut); please report this shape pair")
    return out


def _mesh_islands(builds, options_of, names, threads, on_done=None):
    """Compatible triangulation of every piece of the given island builds, with
    ``options_of(build)``, all pieces at once (:func:`.piece_threads.run_jobs`, which calls
    ``on_done(pieces finished, pieces)``), welded per island: a list of (S, G, T, maps), and the
    CPU seconds of each build's pieces (their threads')."""
    jobs = [(b, k) for b in builds for k in range(len(b.pieces.pieces))]

    def triangulate(job):
        b, k = job
        f = b.pieces.pieces[k]
        t0 = time.thread_time()
        ct = compatible_triangulation(b.pieces.source_points[f], b.pieces.target_points[f], max_edge=b.bounds,
                                      options=options_of(b),
                                      names=(f"{names[0]} {b.what} piece {k}", f"{names[1]} {b.what} piece {k}"))
        return (ct.source_points, ct.target_points, ct.triangles), time.thread_time() - t0

    done = run_jobs(triangulate, jobs, [len(b.pieces.pieces[k]) for b, k in jobs], threads,
                    None if on_done is None else lambda k: on_done(k, len(jobs)))
    meshes, seconds, at = [], [], 0
    for b in builds:
        k = len(b.pieces.pieces)
        meshes.append(weld_pieces(list(b.outline) + [m for m, _ in done[at:at + k]]))
        seconds.append(sum(dt for _, dt in done[at:at + k]))
        at += k
    return meshes, seconds


@dataclass
class _IslandBuild:
    """One island on its way into the mesh: its pair, its cut pieces (``pieces``), the inputs of
    the piece triangulations (``outline`` = the cut island without triangles, ``bounds``,
    ``options``), the welded ``mesh`` (S, G, T, maps), ``times`` (s; ``time_triangulate`` is the
    CPU time of its pieces, which may have run side by side) and which rebuild the mesh is
    (``rebuilt``: "other seed k" or "plain", see :data:`_REBUILDS`; None: the first build)."""
    what: str
    pair: object
    pieces: object
    outline: list
    bounds: object
    options: object
    mesh: tuple = None
    times: dict = field(default_factory=dict)
    rebuilt: str | None = None


def _prepare_island(i, pair, src, tgt, max_edge, options, names):
    """Boundary correspondence and cuts of the i-th island pair, and the options of its pieces."""
    what = f"island {i} ({names[0]} outline {pair.source.outer}, {names[1]} outline {pair.target.outer})"
    t1 = time.perf_counter()
    ls, lt, area_s, area_t = _matched_loops(src, tgt, pair, names, options)
    h_s = float(max_edge)
    bounds = h_s   # 0 or inf: no splitting
    if 0 < h_s < np.inf:
        h_t = h_s * np.sqrt(area_t / area_s)
        for k in range(len(ls)):
            ls[k], lt[k] = _subdivide(ls[k], lt[k], h_s, h_t)
        bounds = (h_s, h_t)  # the island's bounds in every piece, so shared cut edges split alike
    t2 = time.perf_counter()
    pcs = cut_island(ls, lt, name=what)
    t3 = time.perf_counter()
    tris = [(pcs.source_points, pcs.target_points, np.zeros((0, 3), dtype=np.int64))]
    # pieces sharing a cut edge must keep its split points: no boundary vertex may be added;
    # and near misses get no extra work (CompatibleOptions.polish; restarts unless set): the
    # island's smallest angle is that of its worst piece, which the work on another leaves
    piece_opts = options
    if len(pcs.cuts):
        piece_opts = options or CompatibleOptions()
        piece_opts = dataclasses.replace(piece_opts, repair_boundary=False, polish=False,
                                         restarts=0 if piece_opts.restarts is None else piece_opts.restarts)
    return _IslandBuild(what=what, pair=pair, pieces=pcs, outline=tris, bounds=bounds, options=piece_opts,
                        times={"time_match": t2 - t1, "time_cuts": t3 - t2})


def _plain(b):
    """The options of an island's plain build: Delaunay overlay, the old vertex cap, and no joint
    refit (see :func:`_reseeded`)."""
    return dataclasses.replace(b.options or CompatibleOptions(), few_crossings=None, shape_refit=False,
                               max_vertices=max(30 * len(b.pieces.source_points), 3000))


def _reseeded(k):
    """The options of the few-crossing build from the k-th other seed, without the joint refit:
    a rebuild is for the flips, and a refit is kept only where it adds none (on "bad" -> "pod" at
    res. 12 none was: the same meshes, seed 2's build of "a" -> "o" in 2.75 s instead of 3.33 for
    the whole pair; the plain build 1.38 s instead of 2.58)."""
    def options_of(b):
        opts = b.options or CompatibleOptions()
        return dataclasses.replace(opts, seed=opts.seed + k, shape_refit=False)
    return options_of


@dataclass(frozen=True)
class _Rebuild:
    """One more way to build an island: ``label`` (``IslandInfo.stats['rebuilt']``) and
    ``options(build)``, the options of its pieces."""
    label: str
    options: Callable


#: the builds tried for the islands that keep every variant of the default morph flipping, in
#: rounds until one variant flips no island: first the few-crossing build from two other seeds,
#: made side by side, then the plain build.  Measured on "a" -> "o" of "bad" -> "pod" at res. 12
#: (as the benchmark and as Morph Curves read it) and on "e" -> "o" at res. 12, flips of the best
#: variant and smallest angle: other seed 1: 1 / 1 / 0 (8.2 / 8.2 / 7.3 deg), other seed 2:
#: 0 / 0 / 0 (7.5 / 7.5 / 9.5 deg), plain: 0 / 1 / 1 (6.2 / 5.0 / 4.6 deg)
_REBUILDS = ((_Rebuild("other seed 1", _reseeded(1)), _Rebuild("other seed 2", _reseeded(2))),
             (_Rebuild("plain", _plain),))


def _rebuild_flipping(builds, names, threads, report):
    """Few-crossing triangulations change a piece's mesh a lot; where the default morph of the
    whole mesh flips (no variant of :mod:`.island_flips` flips no island), the islands that flip
    are built again (:data:`_REBUILDS`), all builds of a round side by side; in each round an
    island takes, in the round's order, each build that lowers the flipped triangles of the
    default morph of the whole mesh, and the rounds stop once it flips none.  The same for any
    number of threads.  Returns the final flip table (:func:`.island_flips.flip_table`)."""
    t0 = time.perf_counter()
    report(_BUILT, "checking the morph for flipped triangles")
    flips = flip_table([b.mesh[:3] for b in builds])
    spent = (time.perf_counter() - t0) / len(builds)
    for b in builds:
        b.times["time_triangulate"] += spent
    if clean_variant(flips) is not None:
        return flips
    share = (1 - _CHECKED) / len(_REBUILDS)
    for attempt, batch in enumerate(_REBUILDS):
        order = rebuild_order(flips)
        if not order:
            break
        at = _CHECKED + attempt * share
        what = f"{len(order)} part{'s' * (len(order) != 1)} that flip"
        report(at, f"building the {what} again ({', '.join(o.label for o in batch)})")
        tries = [(i, o) for o in batch for i in order]
        alts, seconds = _mesh_islands([dataclasses.replace(builds[i], options=o.options(builds[i])) for i, o in tries],
                                      lambda b: b.options, names, threads,
                                      lambda k, n: report(at + share * (k / n), f"{what}: piece {k} of {n}"))
        for (i, o), alt, dt in zip(tries, alts, seconds):
            b = builds[i]
            t1 = time.perf_counter()
            if least_flips(flips):          # the whole mesh still flips: is this one better?
                alt_flips = variant_flips(*alt[:3])
                if keeps_rebuild(flips, i, alt_flips):
                    b.mesh, b.rebuilt = alt, o.label
                    flips[i] = alt_flips
            b.times["time_triangulate"] += dt + time.perf_counter() - t1
    return flips


def compatible_islands(source, target, *, pairing="auto", max_edge=None, detail=None, options=None,
                       names=("source", "target"), threads=None, progress=None):
    """Compatible triangulation of two shapes given as lists of closed outlines - the entry point
    for curve and text objects with several splines (islands and holes).

    Parameters
    ----------
    source, target : list of (n_k, 2) array_like
        The closed outlines of each shape, e.g. the splines of one curve or text object sampled
        and projected into the plane of the morph (the same 2D frame for both shapes).  Outer
        outlines and holes may come in any order and orientation; an outline inside an odd
        number of others is a hole.  Outlines of one shape must not touch or cross.
    pairing : "auto" | "order"
        How islands (outer outline + holes) and holes are paired between the shapes: "auto" by
        position and area after mapping each shape's bounding box onto the unit square; "order"
        in input order (the k-th outer outline of the source with the k-th of the target, holes
        likewise) - the override when the automatic pairing picks the wrong partners.
    max_edge : float, optional
        Edge length bound in source units (in the target scaled by sqrt(area ratio)), for the
        outlines, the cuts and the interior of every piece; default sqrt(area of the largest
        source island) / ``detail``, one density for all islands.  Outline edges longer than the bound are
        split into equal collinear parts, at the same fractions in both shapes, so the outlines
        do not change.  0 or ``inf``: no splitting at all (outlines as matched, interior not
        refined).
    detail : float, optional
        Default edge bound ``sqrt(area of the largest source island) / detail`` when ``max_edge``
        is None; default ``options.detail`` (CompatibleOptions: 8, Morph Curves' Detail).
    options : CompatibleOptions, optional
        Tuning of the piece triangulations (e.g. ``smooth``); its ``detail`` is the default of
        ``detail`` above (one density for all islands, from the largest).
    names : (str, str)
        Shape names for error messages, e.g. ``("source curve 'Text'", "target curve 'Text.001'")``.
    threads : int, optional
        How many pieces are triangulated at once (:mod:`.piece_threads`; default up to four, one
        per core); the mesh is the same for any number.
    progress : callable(fraction, text), optional
        Called as the pieces get done (fraction in [0, 1] of the work, text for a status bar:
        "piece 3 of 5"); an exception it raises (a cancel) stops the triangulation once the
        pieces running end, and is raised here.

    Returns
    -------
    CompatibleIslands
        One mesh for all islands: ``source_points``, ``target_points``, ``triangles`` (every
        triangle counter-clockwise in both shapes), ready for
        ``ARAPInterpolator(source_points, target_points, triangles)``; ``islands`` tells which
        input outlines each island came from and where its vertices and triangles are.

    Raises
    ------
    ValueError
        With a message fit for the user: a degenerate or self-intersecting outline ("source
        outline 2: ..."), touching outlines, unequal island counts ("source has 2 islands,
        target has 1"), unequal hole counts of a paired island ("island 1: source has 1 hole,
        target has 0"), or a hole that no pair of cuts joins to its outline in both shapes.
    RuntimeError
        An internal failure of the triangulation (the message says so).

    Examples
    --------
    What the Morph Curves operator does (operators/curve_outlines.py, operators/morph_curves.py)
    for a text object or a curve with several splines (for a text object it reads the splines of
    ``obj.evaluated_get(depsgraph).to_curve(depsgraph)``): sample every closed spline as for a
    single outline, project all points of both objects into the common plane of the morph, and
    pass one list per object::

        res = compatible_islands([outline_2d(sp) for sp in src_splines],
                                 [outline_2d(sp) for sp in tgt_splines],
                                 names=(f"source curve '{src.name}'", f"target curve '{tgt.name}'"))
        morph = ARAPInterpolator(res.source_points, res.target_points, res.triangles)

    and report a ``ValueError`` to the user as it is.  ``res.islands[k].loops`` give the boundary
    vertex ids of each input outline (e.g. to rebuild curves from the morphed mesh).

    Method: each hole is joined to the outer outline (or to a hole already joined) by two cuts
    between corresponding outline vertices (straight, or with one bend point placed in each
    shape separately), valid in both shapes; the pieces between the cuts are simple polygons
    with the same vertex sequence in both shapes, so the single-polygon pipeline of §3.1
    triangulates each compatibly, and the pieces weld along the cuts, which are pre-split
    identically on both sides.
    """
    t0 = time.perf_counter()
    if max_edge is not None and not max_edge >= 0:
        raise ValueError(f"max_edge must be a positive length, 0 or inf, got {max_edge}")
    src, isl_s = classify_outlines(source, names[0])
    tgt, isl_t = classify_outlines(target, names[1])
    pairs = pair_islands(src, isl_s, tgt, isl_t, pairing=pairing, names=names)
    stats = {"time_classify": time.perf_counter() - t0, "time_match": 0.0, "time_cuts": 0.0,
             "time_triangulate": 0.0}
    if max_edge is None:   # one density for the whole shape, from its largest island
        detail = (options or CompatibleOptions()).detail if detail is None else detail
        if not detail > 0:
            raise ValueError(f"detail must be positive, got {detail}")
        largest = max(abs(polygon_area(src[p.source.outer]))
                      - sum(abs(polygon_area(src[h])) for h in p.source.holes) for p in pairs)
        max_edge = np.sqrt(largest) / detail
    builds = run_jobs(lambda job: _prepare_island(*job, src, tgt, max_edge, options, names), list(enumerate(pairs)),
                      [len(src[p.source.outer]) + sum(len(src[h]) for h in p.source.holes) for p in pairs], threads)
    def report(fraction, text):
        if progress is not None:
            progress(fraction, text)

    n_pieces = sum(len(b.pieces.pieces) for b in builds)
    report(0.0, f"triangulating {n_pieces} piece{'s' * (n_pieces != 1)}")
    meshes, seconds = _mesh_islands(builds, lambda b: b.options, names, threads,
                                    lambda k, n: report(_BUILT * (k / n), f"triangulated piece {k} of {n}"))
    for b, mesh, dt in zip(builds, meshes, seconds):
        b.mesh, b.times["time_triangulate"] = mesh, dt
    flip_free = None
    if (options or CompatibleOptions()).few_crossings is not None:
        flip_free = clean_variant(_rebuild_flipping(builds, names, threads, report))
    parts, infos = [], []
    n_vert = n_tri = 0
    for b in builds:
        S, G, T, maps = b.mesh
        pcs, pair = b.pieces, b.pair
        loops = _check_mesh(S, G, T, [maps[0][lp] for lp in pcs.loops], b.what)
        cuts = np.array([maps[0][list(c.ends)] for c in pcs.cuts], dtype=np.int64).reshape(-1, 2)
        info = IslandInfo(
            source_outline=pair.source.outer, target_outline=pair.target.outer,
            source_holes=list(pair.source.holes), target_holes=list(pair.target.holes),
            vertices=slice(n_vert, n_vert + len(S)), triangles=slice(n_tri, n_tri + len(T)),
            loops=[lp + n_vert for lp in loops], cuts=cuts + n_vert, n_pieces=len(pcs.pieces),
            stats=dict(b.times, rebuilt=b.rebuilt,
                       min_angle=min(min_triangle_angle(S, T), min_triangle_angle(G, T))))
        parts.append((S, G, T + n_vert))
        infos.append(info)
        n_vert += len(S)
        n_tri += len(T)
        for key in ("time_match", "time_cuts", "time_triangulate"):
            stats[key] += info.stats[key]
    S = np.vstack([p[0] for p in parts])
    G = np.vstack([p[1] for p in parts])
    T = np.vstack([p[2] for p in parts])
    stats["time_total"] = time.perf_counter() - t0
    stats["n_vertices"] = len(S)
    report(1.0, f"{len(S)} vertices")
    stats["min_angle"] = min(info.stats["min_angle"] for info in infos)
    stats["flip_free_variant"] = flip_free
    return CompatibleIslands(source_points=S, target_points=G, triangles=T, islands=infos, stats=stats)
