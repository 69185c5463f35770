"""USD BasisCurves (usd_scenes.Curves) -> linear segments with a bounded geometric error.

Every cubic segment is first rewritten in Bezier form B0..B3 (a fixed 4x4 change of basis).
Cut into n equal parameter steps, each chord stays within
    bound = max|C''| / (8 n^2),   max|C''| <= 6 max(|B0 - 2 B1 + B2|, |B1 - 2 B2 + B3|)
of the curve (the linear-interpolation remainder), so n = ceil(sqrt(max|C''| / (8 tol))).
tol is `max_error` (scene units) or else `rel_error` times the segment's mean radius.
USD semantics: bezier steps by 3 control points, bspline and catmullRom by 1; `pinned` adds the
phantom points 2 P0 - P1 and 2 Pn-1 - Pn-2 so the curve reaches its end points. Widths are
constant (1 value), per vertex (interpolated with the curve's basis) or varying (per segment end).
"""

import numpy as np

TO_BEZIER = {
    "bezier": np.eye(4),
    "bspline": np.array([[1, 4, 1, 0], [0, 4, 2, 0], [0, 2, 4, 0], [0, 1, 4, 1]]) / 6.0,
    "catmullRom": np.array([[0, 6, 0, 0], [-1, 6, 1, 0], [0, 1, 6, -1], [0, 0, 6, 0]]) / 6.0,
}
MAX_SUBDIVISIONS = 256  # per cubic segment; past it the bound (returned) exceeds tol


def _pinned_extend(values, counts):
    """Insert the phantom end values 2 v0 - v1 and 2 vn-1 - vn-2 around every curve."""
    starts = np.cumsum(counts) - counts
    ends = starts + counts - 1
    first = 2 * values[starts] - values[starts + 1]
    last = 2 * values[ends] - values[ends - 1]
    curve = np.repeat(np.arange(len(counts)), counts)
    out = np.empty((len(values) + 2 * len(counts),) + values.shape[1:], values.dtype)
    out[np.arange(len(values)) + 2 * curve + 1] = values  # each curve moves by the phantoms before it
    out[starts + 2 * np.arange(len(counts))] = first
    out[ends + 2 * np.arange(len(counts)) + 2] = last
    return out, counts + 2


def _segment_windows(counts, step):
    """Start index of each 4-point window and its curve, for windows advancing by `step`."""
    nseg = np.where(counts >= 4, (counts - 4) // step + 1, 0)
    curve = np.repeat(np.arange(len(counts)), nseg)
    k = np.arange(nseg.sum()) - np.repeat(np.cumsum(nseg) - nseg, nseg)
    return (np.cumsum(counts) - counts)[curve] + step * k, curve, nseg


def tessellate_curves(c, max_error=None, rel_error=0.5):
    """(p0, p1, r0, r1, strand, error_bound) arrays of linear segments for one Curves prim."""
    pts = np.asarray(c.points, np.float64)
    counts = np.asarray(c.vertex_counts, np.int64)
    widths = np.asarray(c.widths, np.float64).reshape(-1)
    if c.curve_type == "linear":
        if len(widths) not in (1, len(pts)):
            raise ValueError(f"{c.path}: widths has {len(widths)} values, expected 1 or {len(pts)}")
        r = np.broadcast_to(0.5 * widths, (len(pts),))
        start, strand, _ = _segment_windows(counts + 2, 1)  # windows of 2 = windows of 4 on n + 2
        start = start - 2 * strand
        z = np.zeros(len(start))
        return (pts[start].astype(np.float32), pts[start + 1].astype(np.float32), r[start].astype(np.float32),
                r[start + 1].astype(np.float32), strand, z.astype(np.float32))
    if c.basis not in TO_BEZIER:
        raise ValueError(f"{c.path}: unsupported basis {c.basis!r}")
    step = 3 if c.basis == "bezier" else 1
    vertex_widths = len(widths) == len(pts)
    if c.wrap == "pinned" and c.basis != "bezier":
        if vertex_widths:
            widths, _ = _pinned_extend(widths, counts)
        pts, counts = _pinned_extend(pts, counts)
    elif c.wrap not in ("nonperiodic", "pinned"):
        raise ValueError(f"{c.path}: unsupported wrap {c.wrap!r}")
    start, strand, nseg = _segment_windows(counts, step)
    win = start[:, None] + np.arange(4)
    M = TO_BEZIER[c.basis]
    bez = np.einsum("ij,sjk->sik", M, pts[win])  # (S, 4, 3)
    if vertex_widths:
        rad = 0.5 * widths[win] @ M.T  # (S, 4), same basis as the points
    elif len(widths) == 1:
        rad = np.full((len(win), 4), 0.5 * widths[0])
    elif len(widths) == (nseg + 1).sum():  # varying: one width per segment end
        first = np.repeat(np.cumsum(nseg + 1) - (nseg + 1), nseg) + np.arange(len(win)) - np.repeat(np.cumsum(nseg) - nseg, nseg)
        w0, w1 = 0.5 * widths[first], 0.5 * widths[first + 1]
        rad = np.stack([w0, (2 * w0 + w1) / 3, (w0 + 2 * w1) / 3, w1], 1)
    else:
        raise ValueError(f"{c.path}: widths has {len(widths)} values; expected 1, {len(c.points)} or varying")
    d2 = np.maximum(np.linalg.norm(bez[:, 0] - 2 * bez[:, 1] + bez[:, 2], axis=1),
                    np.linalg.norm(bez[:, 1] - 2 * bez[:, 2] + bez[:, 3], axis=1))
    tol = max_error if max_error is not None else rel_error * np.maximum(rad.mean(1), 1e-12)
    n = np.clip(np.ceil(np.sqrt(6.0 * d2 / (8.0 * tol))), 1, MAX_SUBDIVISIONS).astype(np.int64)
    bound = 6.0 * d2 / (8.0 * n * n)
    seg = np.repeat(np.arange(len(n)), n)
    k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    t0, t1 = k / n[seg], (k + 1) / n[seg]

    def bernstein(t):
        s = 1.0 - t
        return np.stack([s**3, 3 * s * s * t, 3 * s * t * t, t**3], 1)

    b0, b1 = bernstein(t0), bernstein(t1)
    p0 = np.einsum("si,sik->sk", b0, bez[seg])
    p1 = np.einsum("si,sik->sk", b1, bez[seg])
    r0 = np.maximum(np.einsum("si,si->s", b0, rad[seg]), 0.0)  # catmullRom widths may overshoot
    r1 = np.maximum(np.einsum("si,si->s", b1, rad[seg]), 0.0)
    f32 = lambda x: x.astype(np.float32)
    return f32(p0), f32(p1), f32(r0), f32(r1), strand[seg], f32(bound[seg])
