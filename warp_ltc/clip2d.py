"""Convex polygons in the projection plane, in fixed-size storage: half-plane splitting and the
difference of a convex piece and a convex occluder (KT et al. 2021, the set difference step).

A half-plane is a line l = (a, b, c) with a^2 + b^2 = 1, inside where a u + b v + c >= 0, so the
side value of a point is its signed distance. Side values within `eps` of zero are snapped to
zero: such a vertex belongs to both halves. This is what makes shared and collinear edges safe:
a piece lying along a line is wholly on one side, never split into a zero-area sliver.

Both halves of a split come from one pass over the same side values, and every crossing point is
interpolated from the edge's inside end, so the two halves (and two pieces sharing that edge,
which traverse it in opposite directions) get bit-identical vertices: no gaps, no overlaps.

A convex n-gon split by a line gives two convex pieces of at most n + 1 vertices each. Vertices
beyond PIECE_VERTS are dropped and recorded in `lost`; callers turn that into an overflow flag.
"""

import warp as wp

PIECE_VERTS = 32  # a 24-vertex light (polygon.CAPACITY) plus 8 cuts
PieceVerts = wp.types.matrix(shape=(PIECE_VERTS, 2), dtype=wp.float32)


@wp.struct
class Piece:
    v: PieceVerts  # rows 0..n-1, counter-clockwise (positive area)
    n: wp.int32
    lost: wp.int32  # 1 if a vertex was dropped for lack of storage


@wp.struct
class PieceSplit:
    inside: Piece  # the part where the side value is >= 0
    outside: Piece  # the part where it is <= 0


@wp.func
def piece_area(p: Piece) -> float:
    """Signed area (shoelace), positive counter-clockwise."""
    s = float(0.0)
    if p.n < 3:
        return s
    a = p.v[p.n - 1]
    for i in range(p.n):
        b = p.v[i]
        s += a[0] * b[1] - a[1] * b[0]
        a = b
    return 0.5 * s


@wp.func
def piece_bounds(p: Piece) -> wp.vec4:
    """(umin, vmin, umax, vmax)."""
    lo = wp.vec2(1.0e30)
    hi = wp.vec2(-1.0e30)
    for i in range(p.n):
        lo = wp.min(lo, p.v[i])
        hi = wp.max(hi, p.v[i])
    return wp.vec4(lo[0], lo[1], hi[0], hi[1])


@wp.func
def bounds_overlap(a: wp.vec4, b: wp.vec4) -> bool:
    return a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]


@wp.func
def side(l: wp.vec3, x: wp.vec2, eps: float) -> float:
    s = l[0] * x[0] + l[1] * x[1] + l[2]
    if wp.abs(s) <= eps:
        return 0.0
    return s


@wp.func
def crossing(a: wp.vec2, sa: float, b: wp.vec2, sb: float) -> wp.vec2:
    """Where segment a-b (strictly opposite sides) meets the line, from its inside end."""
    if sa > 0.0:
        return a + (b - a) * (sa / (sa - sb))
    return b + (a - b) * (sb / (sb - sa))


@wp.func
def cuts(p: Piece, l: wp.vec3, eps: float) -> bool:
    """Some vertex of p lies strictly outside l, i.e. split_piece would change p. Callers test
    this first: a split constructs and copies whole Pieces (zero-filled local storage), while
    most half-planes leave most pieces untouched."""
    for i in range(p.n):
        if side(l, p.v[i], eps) < 0.0:
            return True
    return False


@wp.func
def split_piece(p: Piece, l: wp.vec3, eps: float, want_outside: bool) -> PieceSplit:
    """Sutherland-Hodgman against both sides of l at once (the outside only if want_outside).
    Vertices are written in place and counted past PIECE_VERTS: appending through a function
    would pass and return the Piece by value, copying all its storage per vertex (on the GPU a
    264-byte round trip through local memory each time)."""
    r = PieceSplit()
    if p.n == 0:
        return r
    n_pos = int(0)
    n_neg = int(0)
    for i in range(p.n):
        s = side(l, p.v[i], eps)
        if s > 0.0:
            n_pos += 1
        elif s < 0.0:
            n_neg += 1
    if n_neg == 0:
        r.inside = p  # wholly inside (or on the line): no split, no new vertices
        return r
    if n_pos == 0:
        if want_outside:
            r.outside = p
        return r
    ni = int(0)
    no = int(0)
    a = p.v[p.n - 1]
    sa = side(l, a, eps)
    for i in range(p.n):
        b = p.v[i]
        sb = side(l, b, eps)
        if sa >= 0.0:
            if ni < PIECE_VERTS:
                r.inside.v[ni] = a
            ni += 1
        if want_outside and sa <= 0.0:
            if no < PIECE_VERTS:
                r.outside.v[no] = a
            no += 1
        if (sa > 0.0 and sb < 0.0) or (sa < 0.0 and sb > 0.0):
            h = crossing(a, sa, b, sb)
            if ni < PIECE_VERTS:
                r.inside.v[ni] = h
            ni += 1
            if want_outside:
                if no < PIECE_VERTS:
                    r.outside.v[no] = h
                no += 1
        a = b
        sa = sb
    r.inside.n = wp.min(ni, PIECE_VERTS)
    r.inside.lost = wp.where(ni > PIECE_VERTS, 1, 0)
    r.outside.n = wp.min(no, PIECE_VERTS)
    r.outside.lost = wp.where(no > PIECE_VERTS, 1, 0)
    return r


@wp.func
def clip_piece(p: Piece, l: wp.vec3, eps: float) -> Piece:
    """The part of p inside l."""
    return split_piece(p, l, eps, False).inside
