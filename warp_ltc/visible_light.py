"""The visible-light integrals of one shading point and light (`shadowed_light_integral`): the
entry point of warp_ltc.visibility's steps, dispatched by how many occluders overlap the light.

- None survives step 1's hull test (most pairs): the unshadowed integrals, no other work.
- One overlapping occluder (most of the rest: 2.2 M of the 2.7 M surviving pairs of the 1080p
  shadow frame): visible = I(L) - I(O n L), or 0 where the occluder's cone holds the whole
  light (umbra), in `one_occluder_integrals`. It needs no half-plane buffer, piece pool or
  union: its local storage is a few pieces instead of visibility's ~16 KB, which the GPU
  zero-fills on every call, and it computes what visibility.visible_integrals would, bit for bit.
- A second overlapping occluder: visibility.visible_integrals, from the start.
"""

import warp as wp

from .clip2d import Piece
from .occluders import STAGE_ALL, STAGE_SILHOUETTES, OccluderData
from .polygon import Polygon, ltc_evaluate
from .gnomonic import GnomonicFrame, gnomonic_frame
from .visibility import (
    AREA_EPS, EPS_SNAP, FLAG_PIECES, PART_INSIDE, PART_OVERLAPS, LightHull, ShadowedIntegral, box_outside, hull_culls,
    light_hull, light_minus, light_piece, part_cone, piece_pair, piece_radius, visible_integrals,
)

wp.set_module_options({"enable_backward": False})


@wp.func
def unshadowed_integrals(R: wp.mat33, minv: wp.mat33, light: Polygon, spec: bool) -> ShadowedIntegral:
    """No occluder yet: e = unshadowed = the light's integrals, no flags, no counts."""
    res = ShadowedIntegral()  # zero-initialised
    if light.n < 3:
        return res
    # Positively wound light: clamp rounding-level negatives (seen: -4e-11).
    res.unshadowed[0] = wp.max(ltc_evaluate(R, light), 0.0)
    if spec:
        res.unshadowed[1] = wp.max(ltc_evaluate(minv, light), 0.0)
    res.e = res.unshadowed
    return res


@wp.func
def first_blocker(occ: OccluderData, x: wp.vec3, ng: wp.vec3, eps: float, f: GnomonicFrame,
                  h: LightHull) -> wp.vec3i:
    """Step 1 in one BVH query: (parts the hull test culled before the first that survives it,
    parts tested, parts culled). The first is -1 where no surviving part reaches above x's
    tangent plane (ng, eps): then no occluder can block a ray the path tracer would cast."""
    query = wp.bvh_query_aabb(occ.bvh, h.lo, h.hi)
    part = int(0)
    lead = int(-1)
    tested = int(0)
    culled = int(0)
    while wp.bvh_query_next(query, part):
        if part < occ.num_parts:
            tested += 1
            if hull_culls(occ, part, x, f, h):
                culled += 1
                continue
            if lead < 0:
                lead = culled
            if not box_outside(occ.lower[part], occ.upper[part], x, ng, eps):
                return wp.vec3i(lead, tested, culled)
    return wp.vec3i(-1, tested, culled)


@wp.func
def polygon_light_integral(occ: OccluderData, x: wp.vec3, R: wp.mat33, minv: wp.mat33, light: Polygon, spec: bool,
                           f: GnomonicFrame, h: LightHull, lead: int) -> ShadowedIntegral:
    """shadowed_light_integral after first_blocker found a part: steps 2-5, whose query skips
    re-testing the `lead` parts step 1 culled first."""
    res = unshadowed_integrals(R, minv, light, spec)
    if light.n < 3:
        return res
    return one_occluder_integrals(occ, x, R, minv, light, spec, f, h, res, lead)


@wp.func
def shadowed_light_integral(occ: OccluderData, x: wp.vec3, R: wp.mat33, minv: wp.mat33, light: Polygon,
                            spec: bool) -> ShadowedIntegral:
    """Visible-light integrals at world point x. light: the light's convex polygon relative to
    x in world axes, positively wound (light_shapes.py); R: world -> shading frame; minv: the
    LTC's M^-1 times R. Returns e = (form factor, LTC integral) of the visible part; e[1] is 0
    unless spec. Valid only where flags == 0."""
    if light.n < 3:
        return ShadowedIntegral()  # zero-initialised: e = 0, no flags, no counts

    # Step 1: cull against the hull of x and the light (no tangent plane here: n = 0 never
    # culls); the rest starts over from the first surviving part, in functions whose storage
    # is paid only by the pairs that reach them.
    f = gnomonic_frame(light)
    h = light_hull(x, light, f)
    first = first_blocker(occ, x, wp.vec3(0.0), -1.0, f, h)
    if first[0] >= 0:
        return polygon_light_integral(occ, x, R, minv, light, spec, f, h, first[0])
    res = unshadowed_integrals(R, minv, light, spec)
    res.tested = first[1]
    res.culled = first[2]
    return res


@wp.func
def one_occluder_integrals(occ: OccluderData, x: wp.vec3, R: wp.mat33, minv: wp.mat33, light: Polygon, spec: bool,
                           f: GnomonicFrame, h: LightHull, unshadowed: ShadowedIntegral,
                           known_culled: int) -> ShadowedIntegral:
    """Steps 2-5 while at most one occluder overlaps the light; hands over to visible_integrals
    at the second. Same checks, flags and counters as visible_integrals, in the same order; the
    query repeats step 1's, whose first `known_culled` parts are not tested again."""
    res = unshadowed
    res.tested = 0
    res.culled = 0
    lp = light_piece(f, light)
    radius = piece_radius(lp)
    eps = EPS_SNAP * radius
    area_eps = AREA_EPS * radius * radius
    found = bool(False)
    umbra = bool(False)
    covered = Piece()  # O n L of the one overlapping occluder

    query = wp.bvh_query_aabb(occ.bvh, h.lo, h.hi)
    part = int(0)
    while wp.bvh_query_next(query, part):
        if part >= occ.num_parts:
            continue
        res.tested += 1
        if res.tested <= known_culled or hull_culls(occ, part, x, f, h):
            res.culled += 1
            continue
        c = part_cone(occ, part, x, f, h, lp, eps, area_eps, 0, True)
        if c.kind == PART_INSIDE:
            res.e = wp.vec2(0.0)
            res.flags = 0
            return res
        res.flags = res.flags | c.flags
        if c.kind != PART_OVERLAPS or occ.stages == STAGE_SILHOUETTES:
            continue
        w = c.clip
        if found:
            return visible_integrals(occ, x, R, minv, light, spec, f, h, unshadowed)
        if w.piece.lost != 0:
            res.flags = res.flags | FLAG_PIECES
        found = True
        umbra = not w.cut
        covered = w.piece

    if found:
        res.overlapping = 1
        res.pieces = 1
        if umbra:
            res.e = wp.vec2(0.0)  # what the difference below gives when covered == lp
        elif occ.stages == STAGE_ALL:  # (else: timing the stages before the integration)
            res.e = light_minus(res.unshadowed, piece_pair(f, R, minv, covered, spec))
    return res
