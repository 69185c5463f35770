"""Analytic visibility of a polygonal light (KT et al. 2021, "Fast Analytic Soft Shadows from
Area Lights"): per shading point and light, the LTC and Lambert integrals over the light minus
the union of the occluders' silhouettes.

Steps (entry point: visible_light.shadowed_light_integral, which takes the pairs with at most
one overlapping occluder itself and hands the rest to `visible_integrals` here):
1. Potential occluders: a BVH query with the box of the point and the light, then a finer test
   of each part's box against the hull of the point and the light (the planes through the point
   and each light edge, the light's far plane, the plane through the point facing the light).
   No part survives -> the unshadowed integrals, and no visibility work at all.
2. Each surviving part's silhouette loop, walked from occluders.part_loop_first. The loop's cone
   is the intersection of the half-spaces through the point and each silhouette edge; the walk
   writes those half-planes straight into the line buffer, so loops of any length are exact.
3. Gnomonic projection (gnomonic.py) onto the plane w.d = 1, d inside the light's cone: great
   circles become lines, so the light becomes a convex polygon and each occluder cone a set of
   half-planes. The half-planes are projected, not the occluder's vertices, so occluders
   reaching behind the point need no clipping and can never project to infinity; and they are
   only ever applied inside the light, whose vertices all have w.d > 0. This also replaces
   clipping occluders to the horizon (the paper's step): the light region is kept whole and
   clipped at the horizon by ltc_evaluate after M^-1, exactly as the unshadowed `ltc` method
   does, so a shadowed light with nothing in front of it integrates to the unshadowed value (no
   seams where culling changes).
4. Set difference, as light - (union of occluders within the light):
       visible = I(L) - sum_k I(U_k),  U_k = (O_k n L) \\ (O_1 u ... u O_{k-1})
   U_k are disjoint convex pieces: O_k n L is the light clipped by O_k's half-planes, and
   subtracting a convex O_j from a convex piece P gives the pieces P n out(e_t) n in(e_<t), one
   per edge t of O_j (clip2d.split_piece). Occluders that overlap no earlier one (holes, bars
   across the light, disjoint blockers) thus cost one piece each, whatever their number.
5. Pieces are reprojected (the points d + u e1 + v e2 are directions) and integrated with the
   streamed horizon-clipped loop of polygon.py, for Lambert (R) and the LTC (M^-1 R).

Storage (local, in visible_integrals, which runs only for pairs where a part survives step 1's
hull test): MAX_LINES occluder half-planes of MAX_OVERLAP overlapping occluders, MAX_PIECES
pieces of clip2d.PIECE_VERTS vertices for one U_k. Exceeding any bound, a silhouette
that does not close, an occluder reaching behind the light's far plane (its cone
would over-occlude), or a light too wide to project sets a bit in `flags`: the caller must then
use its fallback (e.g. shadow rays) for that pixel and light; the integrals are not to be used.
"""

import warp as wp

from .clip2d import (
    PIECE_VERTS, Piece, bounds_overlap, clip_piece, cuts, piece_area, piece_bounds, split_piece,
)
from .occluders import (
    LOOP_BROKEN, LOOP_OK, LOOP_OVERFLOW, STAGE_ALL, STAGE_DIFFERENCE, OccluderData, inside_part, part_loop_first,
)
from .gnomonic import GnomonicFrame, gnomonic, plane_line, reproject
from .polygon import Polygon, Vertices, clipped_loop_begin, clipped_loop_edge, clipped_loop_end, cross_precise
from .silhouette import silhouette_next

wp.set_module_options({"enable_backward": False})

MAX_OVERLAP = 64  # occluders whose cone overlaps the light, per call
MAX_LINES = 384  # their half-planes in all (64 hexagonal silhouettes)
MAX_PIECES = 16  # convex pieces of one U_k
EPS_SNAP = 1.0e-6  # side values within this x the light's radius on the plane count as on the line
AREA_EPS = 1.0e-12  # pieces below this x radius^2 are dropped (slivers of no measurable integral)
COS_MIN = 1.0e-3  # the light's vertices must make at least this cosine with the projection axis

FLAG_PIECES = 1  # more than MAX_PIECES pieces, or a piece of more than PIECE_VERTS vertices
FLAG_LOOP = 2  # a silhouette walk that does not close (non-convex part, x on an edge's line), or
#               one longer than OccluderData.max_loop_edges when that is set
FLAG_STRADDLE = 4  # an overlapping occluder has a vertex beyond the light's far plane
FLAG_OCCLUDERS = 8  # more than MAX_OVERLAP overlapping occluders or MAX_LINES half-planes in all
FLAG_AXIS = 16  # no projection axis with every light vertex at cosine > COS_MIN

Lines = wp.types.matrix(shape=(MAX_LINES, 3), dtype=wp.float32)
OverlapBounds = wp.types.matrix(shape=(MAX_OVERLAP, 4), dtype=wp.float32)
LineStart = wp.types.vector(length=MAX_OVERLAP + 1, dtype=wp.int32)
OverlapIndex = wp.types.vector(length=MAX_OVERLAP, dtype=wp.int32)
OverlapArea = wp.types.vector(length=MAX_OVERLAP, dtype=wp.float32)
Pool = wp.types.matrix(shape=(MAX_PIECES * PIECE_VERTS, 2), dtype=wp.float32)
PoolCounts = wp.types.vector(length=MAX_PIECES, dtype=wp.int32)


@wp.struct
class ShadowedIntegral:
    e: wp.vec2  # (Lambert form factor, LTC integral) of the visible light
    unshadowed: wp.vec2  # the same without occluders (for a ratio-estimator fallback)
    flags: int  # FLAG_* bits; nonzero: use the caller's fallback, not e
    tested: int  # parts the BVH returned
    culled: int  # of those, rejected by the hull test
    overlapping: int  # parts whose silhouette overlaps the light
    pieces: int  # convex pieces integrated (the U_k)


@wp.func
def piece_pair(f: GnomonicFrame, R: wp.mat33, minv: wp.mat33, p: Piece, spec: bool) -> wp.vec2:
    """(Lambert, LTC) integrals of a reprojected piece, streamed (any number of vertices)."""
    ad = clipped_loop_begin()
    a_s = clipped_loop_begin()
    a = reproject(f, p.v[p.n - 1])
    for i in range(p.n):
        b = reproject(f, p.v[i])
        ad = clipped_loop_edge(ad, R * a, R * b)
        if spec:
            a_s = clipped_loop_edge(a_s, minv * a, minv * b)
        a = b
    return wp.vec2(clipped_loop_end(ad), wp.where(spec, clipped_loop_end(a_s), 0.0))


@wp.func
def light_minus(full: wp.vec2, occluded: wp.vec2) -> wp.vec2:
    """(Lambert, LTC) of the light, `full` (its unshadowed integrals, >= 0), minus the occluded
    integrals, clamped: the pieces are reprojected, so rounding may leave +-1e-7 of the light
    where occluders cover it all (the one-occluder umbra is exactly 0 before this)."""
    return wp.vec2(wp.clamp(full[0] - occluded[0], 0.0, full[0]), wp.clamp(full[1] - occluded[1], 0.0, full[1]))


@wp.func
def box_outside(lo: wp.vec3, hi: wp.vec3, x: wp.vec3, n: wp.vec3, off: float) -> bool:
    """The whole box has n.(p - x) < off."""
    c = 0.5 * (lo + hi) - x
    h = 0.5 * (hi - lo)
    return wp.dot(n, c) + wp.dot(wp.vec3(wp.abs(n[0]), wp.abs(n[1]), wp.abs(n[2])), h) < off


@wp.func
def straddles(occ: OccluderData, part: int, x: wp.vec3, ell: wp.vec3, far: float) -> bool:
    """Does the part reach beyond the light's far plane (ell.(p - x) = far)? Then its cone
    also covers directions where it is behind the light, and would over-occlude."""
    tol = 1.0e-5 * far + 1.0e-6 * wp.max(wp.max(wp.abs(x[0]), wp.abs(x[1])), wp.abs(x[2]))
    if box_outside(occ.lower[part], occ.upper[part], x, ell, far + tol):
        return False
    for i in range(occ.vert_start[part], occ.vert_start[part + 1]):
        if wp.dot(ell, occ.edges.points[i] - x) > far + tol:
            return True
    return False


@wp.struct
class LightHull:
    """Step 1's bounds of the light seen from x: planes[i] is the inward plane through x and
    light edge i, ell.(p - x) = far the light's far plane (ell points away from x), and lo, hi
    the box of x and the light. Built from a polygon that holds the light (the light itself, or
    a coarser one in its plane, shade.cull_polygon), so culling stays conservative."""

    planes: Vertices
    n: int  # planes in use
    ell: wp.vec3
    far: float
    lo: wp.vec3
    hi: wp.vec3


@wp.func
def light_hull(x: wp.vec3, light: Polygon, f: GnomonicFrame) -> LightHull:
    h = LightHull()
    h.n = light.n
    newell = wp.vec3(0.0)
    h.lo = x
    h.hi = x
    a = light.v[light.n - 1]
    for i in range(light.n):
        b = light.v[i]
        h.planes[i] = cross_precise(b, a)
        newell += cross_precise(a, b)  # Newell normal: exact for planar lights
        h.lo = wp.min(h.lo, x + b)
        h.hi = wp.max(h.hi, x + b)
        a = b
    h.ell = f.d
    if wp.length(newell) > 0.0:
        h.ell = -wp.normalize(newell)  # the winding's normal faces x: ell points away from it
    h.far = 0.0
    for i in range(light.n):
        h.far = wp.max(h.far, wp.dot(h.ell, light.v[i]))
    return h


@wp.func
def hull_culls(occ: OccluderData, part: int, x: wp.vec3, f: GnomonicFrame, h: LightHull) -> bool:
    """The part's box lies wholly outside the hull of x and the light."""
    plo = occ.lower[part]
    phi = occ.upper[part]
    if box_outside(plo, phi, x, f.d, 0.0) or box_outside(plo, phi, x, -h.ell, -h.far):
        return True
    for i in range(h.n):  # most parts are culled (31 M of 34 M in the 1080p frame): stop at the first plane
        if box_outside(plo, phi, x, h.planes[i], 0.0):
            return True
    return False


@wp.struct
class SilhouetteClip:
    """Step 3 for one part: O_k n L and how its silhouette walk ended."""
    piece: Piece  # the light on the plane clipped by the part's cone
    status: int  # LOOP_OK, LOOP_BROKEN or LOOP_OVERFLOW
    lines: int  # half-planes the loop contributes
    never: bool  # one of them excludes the whole side w.d > 0
    cut: bool  # one of them cut the light (False: the cone holds the whole light)


@wp.func
def silhouette_clip(occ: OccluderData, part: int, v0: int, x: wp.vec3, f: GnomonicFrame, lp: Piece,
                    eps: float) -> SilhouetteClip:
    """Walk the part's silhouette loop from vertex v0, one half-plane per edge a -> b, clipping
    the light lp by each (any length: nothing stores the loop)."""
    r = SilhouetteClip()
    r.piece = lp
    r.status = LOOP_BROKEN
    v = v0
    a = occ.edges.points[v0] - x
    for i in range(occ.edge_start[part + 1] - occ.edge_start[part]):  # a closed loop is shorter
        v = silhouette_next(occ.edges, v, x)
        if v < 0:
            break  # LOOP_BROKEN
        b = occ.edges.points[v] - x
        l = plane_line(f, cross_precise(b, a))
        a = b
        if l[0] == 0.0 and l[1] == 0.0:
            if l[2] < 0.0:
                r.never = True
        elif r.lines == MAX_LINES:
            r.status = LOOP_OVERFLOW
            break
        elif occ.max_loop_edges > 0 and r.lines == occ.max_loop_edges:
            break  # longer than the user's bound: LOOP_BROKEN, so FLAG_LOOP and the fallback
        else:
            r.lines += 1
            if occ.stages >= STAGE_DIFFERENCE and cuts(r.piece, l, eps):
                r.piece = clip_piece(r.piece, l, eps)
                r.cut = True
        if v == v0:
            r.status = LOOP_OK
            break
    return r


@wp.func
def light_piece(f: GnomonicFrame, light: Polygon) -> Piece:
    lp = Piece()
    lp.n = light.n  # <= polygon.CAPACITY < PIECE_VERTS
    for i in range(light.n):
        lp.v[i] = gnomonic(f, light.v[i])
    return lp


@wp.func
def piece_radius(p: Piece) -> float:
    r = float(0.0)
    for i in range(p.n):
        r = wp.max(r, wp.length(p.v[i]))
    return r


PART_NONE = wp.constant(0)  # the part does not cover any of the light (or is flagged)
PART_INSIDE = wp.constant(1)  # the point lies inside the part: no light is visible
PART_OVERLAPS = wp.constant(2)  # its cone covers part of the light: cone.clip.piece


@wp.struct
class PartCone:
    kind: int
    flags: int  # FLAG_* bits this part sets
    v0: int  # first vertex of its silhouette loop
    clip: SilhouetteClip


@wp.func
def part_cone(occ: OccluderData, part: int, x: wp.vec3, f: GnomonicFrame, h: LightHull, lp: Piece, eps: float,
              area_eps: float, lines_before: int, room: bool) -> PartCone:
    """Steps 2-3 for a part that passed the hull test: its silhouette cone clipped to the light
    lp. `lines_before` half-planes are stored already; room: whether another occluder fits."""
    r = PartCone()
    r.v0 = part_loop_first(occ, part, x)
    if r.v0 < 0:
        if inside_part(occ, part, x):
            r.kind = PART_INSIDE
        return r
    if f.cos_min <= COS_MIN:
        r.flags = FLAG_AXIS
        return r
    if not room:
        r.flags = FLAG_OCCLUDERS
        return r
    w = silhouette_clip(occ, part, r.v0, x, f, lp, eps)
    if w.status == LOOP_OK and lines_before + w.lines > MAX_LINES:
        w.status = LOOP_OVERFLOW
    if w.status != LOOP_OK:
        r.flags = wp.where(w.status == LOOP_OVERFLOW, FLAG_OCCLUDERS, FLAG_LOOP)
        return r
    if w.never or w.piece.n < 3 or piece_area(w.piece) <= area_eps:
        return r
    if straddles(occ, part, x, h.ell, h.far):
        r.flags = FLAG_STRADDLE
        return r
    r.kind = PART_OVERLAPS
    r.clip = w
    return r


@wp.func
def visible_integrals(occ: OccluderData, x: wp.vec3, R: wp.mat33, minv: wp.mat33, light: Polygon, spec: bool,
                      f: GnomonicFrame, h: LightHull, unshadowed: ShadowedIntegral) -> ShadowedIntegral:
    """Steps 2-5 of shadowed_light_integral, from its unshadowed result (counters restart)."""
    res = unshadowed
    res.tested = 0
    res.culled = 0
    # The light on the plane, its scale, and the running state.
    lp = light_piece(f, light)
    radius = piece_radius(lp)
    eps = EPS_SNAP * radius
    area_eps = AREA_EPS * radius * radius
    lines = Lines()
    bounds = OverlapBounds()
    line_start = LineStart()
    area = OverlapArea()
    n_occ = int(0)
    n_lines = int(0)
    pool = Pool()
    counts = PoolCounts()
    occluded = wp.vec2(0.0)
    umbra = bool(False)  # one occluder's cone holds the whole light

    query = wp.bvh_query_aabb(occ.bvh, h.lo, h.hi)
    part = int(0)
    while wp.bvh_query_next(query, part):
        if part >= occ.num_parts:
            continue
        res.tested += 1
        if hull_culls(occ, part, x, f, h):
            res.culled += 1
            continue

        # Steps 2-3: the silhouette cone (walked edge by edge: any length) and O_k n L.
        c = part_cone(occ, part, x, f, h, lp, eps, area_eps, n_lines, n_occ < MAX_OVERLAP)
        if c.kind == PART_INSIDE:
            res.e = wp.vec2(0.0)
            res.flags = 0
            return res
        res.flags = res.flags | c.flags
        if c.kind != PART_OVERLAPS:
            continue
        p0 = c.clip.piece
        umbra = umbra or not c.clip.cut
        v0 = c.v0
        first = n_lines  # store the half-planes (the walk again: only overlapping parts get here)
        v = v0
        a = occ.edges.points[v0] - x
        for i in range(occ.edge_start[part + 1] - occ.edge_start[part]):
            v = silhouette_next(occ.edges, v, x)
            b = occ.edges.points[v] - x
            l = plane_line(f, cross_precise(b, a))
            a = b
            if l[0] != 0.0 or l[1] != 0.0:
                lines[n_lines] = l
                n_lines += 1
            if v == v0:
                break
        if p0.lost != 0:
            res.flags = res.flags | FLAG_PIECES
        b0 = piece_bounds(p0)
        bounds[n_occ, 0] = b0[0]
        bounds[n_occ, 1] = b0[1]
        bounds[n_occ, 2] = b0[2]
        bounds[n_occ, 3] = b0[3]
        area[n_occ] = piece_area(p0)
        line_start[n_occ] = first
        line_start[n_occ + 1] = n_lines
        n_occ += 1
    res.overlapping = n_occ

    # Step 4, largest O_k n L first: an occluder inside an earlier, larger one then leaves
    # nothing, and one overlapping it a few pieces, instead of splitting the larger one around
    # it (insertion sort; n_occ <= MAX_OVERLAP).
    order = OverlapIndex()
    for k in range(n_occ):
        order[k] = k
        j = k
        while j > 0 and area[order[j - 1]] < area[order[j]]:
            tmp = order[j - 1]
            order[j - 1] = order[j]
            order[j] = tmp
            j -= 1
    for rank in range(n_occ):
        ok = order[rank]
        p0 = lp
        for t in range(line_start[ok], line_start[ok + 1]):
            if cuts(p0, lines[t], eps):
                p0 = clip_piece(p0, lines[t], eps)
        b0 = wp.vec4(bounds[ok, 0], bounds[ok, 1], bounds[ok, 2], bounds[ok, 3])

        # U_k = (O_k n L) minus the occluders before it.
        for k in range(p0.n):
            pool[k] = p0.v[k]
        counts[0] = p0.n
        n_pieces = int(1)
        for jr in range(rank):
            j = order[jr]
            bj = wp.vec4(bounds[j, 0], bounds[j, 1], bounds[j, 2], bounds[j, 3])
            if not bounds_overlap(bj, b0):
                continue
            n0 = n_pieces
            for i in range(n0):
                p = Piece()
                p.n = counts[i]
                for k in range(p.n):
                    p.v[k] = pool[i * PIECE_VERTS + k]
                if not bounds_overlap(piece_bounds(p), bj):
                    continue
                counts[i] = 0  # slot i takes the first piece outside O_j, if any
                rem = p
                for t in range(line_start[j], line_start[j + 1]):
                    if not cuts(rem, lines[t], eps):
                        continue  # rem wholly inside this half-plane: nothing outside it, rem unchanged
                    sp = split_piece(rem, lines[t], eps, True)
                    if sp.inside.lost != 0 or sp.outside.lost != 0:
                        res.flags = res.flags | FLAG_PIECES
                    out = sp.outside
                    if out.n >= 3 and piece_area(out) > area_eps:
                        slot = int(-1)
                        if counts[i] == 0:
                            slot = i
                        elif n_pieces < MAX_PIECES:
                            slot = n_pieces
                            n_pieces += 1
                        else:
                            res.flags = res.flags | FLAG_PIECES
                        if slot >= 0:
                            for k in range(out.n):
                                pool[slot * PIECE_VERTS + k] = out.v[k]
                            counts[slot] = out.n
                    rem = sp.inside
                    if rem.n < 3:
                        break
                # what is left of rem lies inside O_j: already in an earlier U_j
            kept = int(0)  # compact the emptied slots
            for i in range(n_pieces):
                if counts[i] > 0:
                    if kept != i:
                        for k in range(counts[i]):
                            pool[kept * PIECE_VERTS + k] = pool[i * PIECE_VERTS + k]
                        counts[kept] = counts[i]
                    kept += 1
            n_pieces = kept
            if n_pieces == 0:
                break

        # Step 5: integrate U_k.
        if occ.stages != STAGE_ALL:
            n_pieces = 0  # timing the stages before it
        for i in range(n_pieces):
            p = Piece()
            p.n = counts[i]
            for k in range(p.n):
                p.v[k] = pool[i * PIECE_VERTS + k]
            occluded += piece_pair(f, R, minv, p, spec)
        res.pieces += n_pieces

    if n_occ > 0 and occ.stages == STAGE_ALL:
        res.e = wp.where(umbra, wp.vec2(0.0), light_minus(res.unshadowed, occluded))
    return res
