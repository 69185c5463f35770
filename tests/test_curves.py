"""Curve geometry: tessellation bound, USD segment semantics, ray-fibre hits (t, h, tangent), BVH
against brute force, self-intersection of exit rays, procedural hair written as USD."""

import numpy as np
import pytest
import warp as wp

from usd_scenes.scene import Curves
from warp_hair.bsdf import HairMaterial, hair_bsdf_eval, hair_bsdf_setup, hair_frame
from warp_hair.curves import (CurveBVH, CurveGeometry, Segments, curves_any_hit, curves_closest_hit, curves_to_segments,
                              ray_segment, require_16_byte_aligned, segment_entry)
from warp_hair import obb_build
from warp_hair.generate import hair_on_sphere, write_hair_usd
from warp_hair.radix_bvh import EMPTY
from warp_hair.tessellate import tessellate_curves

from conftest import DEVICES  # CUDA builds the traversal without the leaf climb (curves.from_leaf_compiled)

DEVICE = "cpu"
# Independent reference: each basis in its textbook power form, weights of P[i..i+3] at t.
BASIS = {
    "bezier": lambda t: np.stack([(1 - t) ** 3, 3 * t * (1 - t) ** 2, 3 * t * t * (1 - t), t**3], 1),
    "bspline": lambda t: np.stack([(1 - t) ** 3, 3 * t**3 - 6 * t * t + 4, -3 * t**3 + 3 * t * t + 3 * t + 1, t**3], 1) / 6,
    "catmullRom": lambda t: 0.5 * np.stack([-t**3 + 2 * t * t - t, 3 * t**3 - 5 * t * t + 2, -3 * t**3 + 4 * t * t + t, t**3 - t * t], 1),
}


def reference_curve(p, basis, wrap, n=4000):
    if wrap == "pinned" and basis != "bezier":
        p = np.concatenate([[2 * p[0] - p[1]], p, [2 * p[-1] - p[-2]]])
    step = 3 if basis == "bezier" else 1
    t = np.linspace(0, 1, n)
    return np.concatenate([BASIS[basis](t) @ p[i:i + 4] for i in range(0, len(p) - 3, step)])


def distance_to_polyline(q, p0, p1):
    a = p1 - p0
    u = np.clip(np.einsum("qsk,sk->qs", q[:, None] - p0[None], a) / np.einsum("sk,sk->s", a, a), 0, 1)
    return np.min(np.linalg.norm(q[:, None] - (p0[None] + u[..., None] * a[None]), axis=2), axis=1)


@pytest.mark.parametrize("basis", ["bezier", "bspline", "catmullRom"])
@pytest.mark.parametrize("wrap", ["nonperiodic", "pinned"])
def test01_tessellation_error_within_bound(basis, wrap):
    p = np.random.default_rng(1).normal(size=(10, 3))
    c = Curves("/c", p.astype(np.float32), np.array([10]), np.array([0.05], np.float32), "cubic", basis, wrap)
    p0, p1, _, _, _, bound = tessellate_curves(c, max_error=1e-3)
    dist = distance_to_polyline(reference_curve(p, basis, wrap), p0.astype(np.float64), p1.astype(np.float64))
    assert bound.max() <= 1e-3
    assert dist.max() <= bound.max() + 1e-6, (dist.max(), bound.max())
    assert dist.max() > 0.2 * bound.max()  # the bound is not vacuous


@pytest.mark.parametrize("basis,wrap,n_seg", [("bezier", "nonperiodic", 3), ("bspline", "nonperiodic", 7),
                                              ("catmullRom", "nonperiodic", 7), ("bspline", "pinned", 9),
                                              ("catmullRom", "pinned", 9)])
def test02_usd_segment_counts_and_widths(basis, wrap, n_seg):
    # Collinear, evenly spaced control points: every cubic segment is exact as one chord.
    p = np.stack([np.arange(10.0), np.zeros(10), np.zeros(10)], 1).astype(np.float32)
    widths = np.linspace(0.2, 0.1, 10).astype(np.float32)
    c = Curves("/c", p, np.array([10]), widths, "cubic", basis, wrap)
    p0, p1, r0, r1, _, _ = tessellate_curves(c)
    assert len(p0) == n_seg
    if wrap == "pinned":  # pinned reaches the end points, with their widths
        assert np.allclose(p0[0], p[0], atol=1e-5) and np.allclose(p1[-1], p[-1], atol=1e-5)
        assert np.isclose(r0[0], 0.1) and np.isclose(r1[-1], 0.05)
    lin = tessellate_curves(Curves("/l", p, np.array([4, 6]), np.array([0.3], np.float32)))
    assert len(lin[0]) == 3 + 5 and np.all(lin[2] == np.float32(0.15))


@wp.kernel
def segment_kernel(o: wp.array[wp.vec3], d: wp.vec3, out: wp.array[wp.vec4]):
    i = wp.tid()
    out[i] = ray_segment(o[i], d, wp.vec3(-1.0, 0.0, 0.0), wp.vec3(1.0, 0.0, 0.0), 0.1, 0.1)


def test03_hit_t_and_h_across_the_fibre():
    off = np.linspace(-0.12, 0.12, 25)
    o = np.stack([np.zeros_like(off), off, np.full_like(off, 5.0)], 1).astype(np.float32)
    out = wp.empty(len(off), dtype=wp.vec4, device=DEVICE)
    wp.launch(segment_kernel, len(off), [wp.array(o, dtype=wp.vec3, device=DEVICE), wp.vec3(0.0, 0.0, -1.0), out], device=DEVICE)
    t, h = out.numpy()[:, 0], out.numpy()[:, 1]
    inside = np.abs(off) < 0.1 - 1e-6
    assert np.all(t[~inside] < 0) and np.all(t[inside] > 0)
    assert np.allclose(t[inside], 5.0 - np.sqrt(0.01 - off[inside] ** 2), atol=1e-5)
    # y = tangent x d = (+X) x (-Z) = +Y: h is the offset along +Y over the radius.
    assert np.allclose(h[inside], off[inside] / 0.1, atol=1e-5)


@wp.kernel
def random_segment_kernel(o: wp.array[wp.vec3], d: wp.array[wp.vec3], p0: wp.array[wp.vec3], p1: wp.array[wp.vec3],
                          r0: wp.array[float], r1: wp.array[float], out: wp.array[wp.vec4]):
    i = wp.tid()
    out[i] = ray_segment(o[i], d[i], p0[i], p1[i], r0[i], r1[i])


def capsule_entry(o, d, p0, p1, r):
    """Textbook ray-capsule entry in float64 (points within r of the segment), inf if missed:
    the infinite cylinder's quadratic kept between the end planes, else the end spheres."""
    a = p1 - p0
    L = np.linalg.norm(a)
    ah = a / L
    best = np.inf
    w = o - p0
    dp, wp_ = d - np.dot(d, ah) * ah, w - np.dot(w, ah) * ah  # components across the axis
    A, B, C = np.dot(dp, dp), 2 * np.dot(dp, wp_), np.dot(wp_, wp_) - r * r
    if A > 1e-14 and B * B - 4 * A * C >= 0:
        t = (-B - np.sqrt(B * B - 4 * A * C)) / (2 * A)
        if t >= 0 and 0 <= np.dot(w + t * d, ah) <= L:
            best = t
    for c in (p0, p1):
        s = np.dot(c - o, d)
        q = r * r - np.dot(o + s * d - c, o + s * d - c)
        if q >= 0 and s - np.sqrt(q) >= 0:
            best = min(best, s - np.sqrt(q))
    return best


def test03b_segment_hits_match_a_float64_capsule():
    """Rays passing each side of a capsule's surface (cylinder, end caps, beyond the ends) hit
    exactly where a float64 textbook capsule says, away from grazing."""
    rng = np.random.default_rng(12)
    n = 6000
    p0 = rng.normal(size=(n, 3))
    a = rng.normal(size=(n, 3))
    p1 = p0 + a * rng.uniform(0.05, 2.0, (n, 1))
    r = rng.uniform(0.005, 0.2, n)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    u = rng.uniform(-0.3, 1.3, (n, 1))
    side = np.cross(d, rng.normal(size=(n, 3)))
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    target = p0 + u * (p1 - p0) + side * (rng.uniform(0, 1.5, (n, 1)) * r[:, None])
    o = target - d * rng.uniform(1.0, 4.0, (n, 1))
    f32 = lambda x, dt=wp.vec3: wp.array(x.astype(np.float32), dtype=dt, device=DEVICE)  # noqa: E731
    out = wp.empty(n, dtype=wp.vec4, device=DEVICE)
    wp.launch(random_segment_kernel, n, [f32(o), f32(d), f32(p0), f32(p1), f32(r, float), f32(r, float), out], device=DEVICE)
    t = out.numpy()[:, 0]
    ref = np.array([capsule_entry(o[i], d[i], p0[i], p1[i], r[i]) for i in range(n)])
    # grazing: the ray's distance to the segment within 1e-4 r of the radius
    seg_u = np.clip(np.einsum("ik,ik->i", target - p0, p1 - p0) / np.einsum("ik,ik->i", p1 - p0, p1 - p0), 0, 1)
    hit, clear = np.isfinite(ref), np.ones(n, bool)
    for i in range(n):  # distance from the ray's line to the segment, by dense sampling of the axis
        q = p0[i] + np.linspace(0, 1, 2001)[:, None] * (p1[i] - p0[i]) - o[i]
        dist = np.min(np.linalg.norm(q - np.outer(q @ d[i], d[i]), axis=1))
        clear[i] = abs(dist - r[i]) > 2e-3 * r[i]
    assert 0.3 < hit.mean() < 0.7 and clear.mean() > 0.95 and seg_u.std() > 0.2
    assert np.array_equal((t >= 0)[clear], hit[clear])
    assert np.allclose(t[clear & hit], ref[clear & hit], rtol=0, atol=2e-5 * (1 + np.abs(ref[clear & hit]).max()))


@wp.kernel
def mirror_kernel(g: CurveGeometry, o: wp.array[wp.vec3], d: wp.array[wp.vec3], out: wp.array[wp.vec3]):
    i = wp.tid()
    hit = curves_closest_hit(g, o[i], d[i], 0.0, 1.0e30, -1, 0.0)
    p = o[i] + hit.t * d[i]
    n = wp.normalize(p - hit.axis)
    wi = d[i] - 2.0 * wp.dot(d[i], n) * n  # the mirror reflection off the cylinder at the hit
    frame = hair_frame(hit.tangent, -d[i])
    m = HairMaterial()
    m.eta = 1.55
    m.beta_m = 0.05
    m.beta_n = 0.05
    b = hair_bsdf_setup(m, hit.h)
    wl = frame * wi
    out[i] = wp.vec3(hair_bsdf_eval(b, frame * (-d[i]), wl)[1],
                     hair_bsdf_eval(b, frame * (-d[i]), wp.vec3(wl[0], -wl[1], wl[2]))[1], hit.h)


def test04_hit_h_matches_the_bsdf_frame():
    """End to end: with h and the frame from a real hit, the R lobe peaks at the mirror direction."""
    seg = Segments(np.array([[0, 0, -1]], np.float32), np.array([[0.3, 0.2, 1]], np.float32), np.array([0.1], np.float32),
                   np.array([0.1], np.float32), np.zeros(1, np.int32), np.zeros(1, np.int32), np.zeros(1, np.float32))
    bvh = CurveBVH(seg, DEVICE, split_aspect=None)
    rng = np.random.default_rng(2)
    d = rng.normal(size=(64, 3)) * [1, 1, 0.3]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = np.array([0.15, 0.1, 0.0]) + 0.07 * np.cross(d, [0, 0, 1]) / np.linalg.norm(np.cross(d, [0, 0, 1]), axis=1, keepdims=True) * rng.uniform(-1, 1, (64, 1)) - 3 * d
    out = wp.empty(64, dtype=wp.vec3, device=DEVICE)
    wp.launch(mirror_kernel, 64, [bvh.geometry, wp.array(o.astype(np.float32), dtype=wp.vec3, device=DEVICE),
                                  wp.array(d.astype(np.float32), dtype=wp.vec3, device=DEVICE), out], device=DEVICE)
    f_mirror, f_flipped, h = out.numpy().T
    strong = np.abs(h) > 0.2  # near h = 0 the two directions coincide
    assert strong.sum() > 20
    assert np.all(f_mirror[strong] > 10.0 * f_flipped[strong])




@wp.kernel
def brute_kernel(g: CurveGeometry, n: int, o: wp.array[wp.vec3], d: wp.array[wp.vec3], out: wp.array[float]):
    i = wp.tid()
    best = float(1.0e30)
    for s in range(n):
        r = segment_entry(g, s, o[i], d[i])
        if r[0] >= 0.0 and r[0] < best:
            best = r[0]
    out[i] = best


@pytest.mark.parametrize("builder", ["ploc", "radix"])
@pytest.mark.parametrize("style", ["straight", "curly"])
def test05_bvh_matches_brute_force_and_splitting_keeps_hits(style, builder):
    c = hair_on_sphere(60, style=style, width_root=0.01, width_tip=0.01, seed=3)
    seg = curves_to_segments([c])
    rng = np.random.default_rng(4)
    o = np.array([0.0, 0.5, 4.0]) + rng.uniform(-1.2, 1.2, (4000, 3)) * [1, 1, 0]
    d = np.array([0.0, 0.0, -1.0]) + rng.normal(0, 0.05, (4000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    bvh = CurveBVH(seg, DEVICE, split_aspect=None, builder=builder)
    out = wp.empty(len(o), dtype=float, device=DEVICE)
    wo, wd = wp.array(o.astype(np.float32), dtype=wp.vec3, device=DEVICE), wp.array(d.astype(np.float32), dtype=wp.vec3, device=DEVICE)
    wp.launch(brute_kernel, len(o), [bvh.geometry, len(seg.p0), wo, wd, out], device=DEVICE)
    ref = out.numpy()
    hits = bvh.intersect(o, d)[0]
    split = CurveBVH(seg, DEVICE, split_aspect=1.0, builder=builder).intersect(o, d)[0]
    assert 0.05 < (ref < 1e30).mean() < 0.95
    assert np.array_equal(hits[:, 2] >= 0, ref < 1e30)
    assert np.allclose(hits[ref < 1e30, 0], ref[ref < 1e30], rtol=0, atol=1e-6)
    # Constant width: the pieces' union is the same surface, so the same rays hit at the same t.
    assert np.array_equal(split[:, 2] >= 0, ref < 1e30)
    assert np.allclose(split[ref < 1e30, 0], ref[ref < 1e30], rtol=0, atol=1e-4)
    with pytest.raises(ValueError, match="builder 'sah'"):
        CurveBVH(seg, DEVICE, builder="sah")


def test05c_axis_aligned_rays_match_brute_force():
    """Directions with exactly zero components (slab tests meet 0 * inf there) and origins on box
    faces: the tree finds what brute force finds."""
    c = hair_on_sphere(80, style="curly", width_root=0.01, width_tip=0.01, seed=4)
    seg = curves_to_segments([c])
    bvh = CurveBVH(seg, DEVICE, split_aspect=8.0)
    rng = np.random.default_rng(5)
    axes = np.eye(3)[rng.integers(0, 3, 3000)] * rng.choice([-1.0, 1.0], (3000, 1))
    o = rng.uniform(-1.2, 1.2, (3000, 3)) - 3.0 * axes
    o[:50] = np.floor(o[:50] * 10) / 10  # on box faces, some exactly
    wo, wd = wp.array(o.astype(np.float32), dtype=wp.vec3, device=DEVICE), wp.array(axes.astype(np.float32), dtype=wp.vec3, device=DEVICE)
    out = wp.empty(len(o), dtype=float, device=DEVICE)
    wp.launch(brute_kernel, len(o), [bvh.geometry, len(bvh.segments.p0), wo, wd, out], device=DEVICE)
    ref = out.numpy()
    hits = bvh.intersect(o, axes)[0]
    assert (ref < 1e30).sum() > 100 and np.isfinite(hits).all()
    assert np.array_equal(hits[:, 2] >= 0, ref < 1e30)
    assert np.allclose(hits[ref < 1e30, 0], ref[ref < 1e30], rtol=0, atol=1e-6)


@pytest.mark.parametrize("offset", [0.0, 1.0e4])
def test05f_degenerate_fibres_under_oriented_boxes(offset):
    """Subtrees whose direction tensor is rank 1 (exactly coincident copies of one diagonal
    strand) or zero (zero-length segments, i.e. spheres), beside ordinary fibres, near the origin
    and 1e4 away: every node record is finite and the tree finds what brute force finds."""
    rng = np.random.default_rng(8)
    n = 400
    p0 = rng.uniform(-1, 1, (n, 3))
    p1 = p0 + rng.normal(0, 0.05, (n, 3))
    p0[:100] = [0.1, 0.2, 0.3]  # one diagonal strand, copied 100 times
    p1[:100] = [0.5, 0.6, 0.7]
    p1[100:200] = p0[100:200]  # zero length
    c = np.array([offset, -offset, 0.5 * offset])
    seg = Segments(p0=(p0 + c).astype(np.float32), p1=(p1 + c).astype(np.float32),
                   r0=np.full(n, 0.01, np.float32), r1=np.full(n, 0.01, np.float32),
                   prim=np.zeros(n, np.int32), strand=np.arange(n, dtype=np.int32), error_bound=np.zeros(n, np.float32))
    bvh = CurveBVH(seg, DEVICE, split_aspect=None)
    nodes = bvh.nodes.numpy()
    assert all(np.isfinite(nodes[f]).all() for f in nodes.dtype.names if f != "child")
    o = c + rng.uniform(-1, 1, (3000, 3)) + [0.0, 0.0, 3.0]
    d = rng.normal(0, 0.3, (3000, 3)) + [0.0, 0.0, -1.0]
    aim = rng.random(3000) < 0.3  # a third aimed at the copied strand and at the spheres
    d[aim] = (c + np.where(rng.random((aim.sum(), 1)) < 0.5, [0.3, 0.4, 0.5], p0[rng.integers(100, 200, aim.sum())])) - o[aim]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    wo, wd = wp.array(o.astype(np.float32), dtype=wp.vec3, device=DEVICE), wp.array(d.astype(np.float32), dtype=wp.vec3, device=DEVICE)
    out = wp.empty(len(o), dtype=float, device=DEVICE)
    wp.launch(brute_kernel, len(o), [bvh.geometry, n, wo, wd, out], device=DEVICE)
    ref = out.numpy()
    hits = bvh.intersect(o, d)[0]
    assert (ref < 1e30).sum() > 500 and np.isfinite(hits).all()
    assert np.array_equal(hits[:, 2] >= 0, ref < 1e30)
    assert np.allclose(hits[ref < 1e30, 0], ref[ref < 1e30], rtol=0, atol=1e-6 * (1.0 + offset))


def test05e_misaligned_arrays_are_refused():
    """The 16-byte loads need aligned records: a view 4 bytes into an allocation is refused by
    name, the allocation itself is accepted."""
    base = wp.zeros(8, dtype=wp.vec4, device="cpu")
    require_16_byte_aligned("a", base)
    view = wp.array(ptr=base.ptr + 4, dtype=wp.vec4, shape=(4,), device="cpu")
    with pytest.raises(RuntimeError, match="CurveBVH.a: the array at 0x[0-9a-f]+ is not 16-byte aligned"):
        require_16_byte_aligned("CurveBVH.a", view)


def quat_frames(packed: np.ndarray) -> np.ndarray:
    """float64 frames (rows) of CurveNode.quat: int16 pairs x | y << 16, z | w << 16, over 32767;
    the transpose of the textbook rotation matrix of (x, y, z, w)."""
    p = packed.astype(np.int64) & 0xFFFFFFFF
    lo, hi = (p & 0xFFFF).astype(np.int16), (p >> 16).astype(np.int16)
    x, y, z, w = (v.astype(np.float64) / 32767.0 for v in (lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1]))
    R = np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                  np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                  np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], 1)
    return np.transpose(R, (0, 2, 1))


@wp.kernel
def quat_round_trip_kernel(frames: wp.array[wp.mat33], out: wp.array[wp.mat33], packed: wp.array[wp.vec2i]):
    i = wp.tid()
    packed[i] = obb_build.quat_of_frame(frames[i])
    out[i] = obb_build.frame_from_quat(packed[i])


def test05g_packed_frames_round_trip():
    """quat_of_frame / frame_from_quat: random rotations (and the identity) come back within the
    int16 step, the packing matches the float64 decoding above, and IDENTITY_QUAT is the identity."""
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(500, 3, 3)))
    q *= np.sign(np.linalg.det(q))[:, None, None]  # proper rotations
    q[0] = np.eye(3)
    frames = wp.array(q.astype(np.float32), dtype=wp.mat33, device="cpu")
    out = wp.empty_like(frames)
    packed = wp.empty(len(q), dtype=wp.vec2i, device="cpu")
    wp.launch(quat_round_trip_kernel, len(q), [frames, out, packed], device="cpu")
    assert np.abs(out.numpy() - q).max() < 2e-4
    assert np.abs(quat_frames(packed.numpy()) - out.numpy()).max() < 1e-6
    assert np.array_equal(quat_frames(np.array([obb_build.IDENTITY_QUAT])), np.eye(3)[None])


def test05d_oriented_boxes_hold_every_capsule_below_them():
    """Every child box, in its node's frame (obb_build.CurveNode.quat, decoded in float64), contains
    in float64 the whole capsule of every segment below it: end points +- radius along each
    axis of the frame; and on hair most nodes are oriented (the eigen-frames work)."""
    c = hair_on_sphere(150, style="curly", width_root=0.01, width_tip=0.004, seed=6)
    bvh = CurveBVH(curves_to_segments([c]), DEVICE, split_aspect=8.0)
    assert bvh.oriented_share > 0.5
    nodes = bvh.nodes.numpy()
    frames = quat_frames(nodes["quat"])
    box = {s: (nodes[f"lo_{s}"].astype(np.float64), nodes[f"hi_{s}"].astype(np.float64)) for s in "lr"}
    child = nodes["child"].astype(np.int64)
    parent, leaf_parent = bvh.parent.numpy(), bvh.leaf_parent.numpy()
    sg = bvh.segments
    p0, p1, r = sg.p0.astype(np.float64), sg.p1.astype(np.float64), np.maximum(sg.r0, sg.r1).astype(np.float64)
    leaf, node, below = np.arange(len(p0)), leaf_parent.astype(np.int64), -np.arange(1, len(p0) + 1)
    checked = 0
    while len(leaf):
        left = child[node, 0] == below
        assert np.all(left | (child[node, 1] == below))
        lo = np.where(left[:, None], box["l"][0][node], box["r"][0][node])
        hi = np.where(left[:, None], box["l"][1][node], box["r"][1][node])
        f = frames[node]
        reach = r[leaf][:, None] * np.linalg.norm(f, axis=2)
        for p in (p0[leaf], p1[leaf]):
            q = np.einsum("nkj,nj->nk", f, p)
            assert np.all(q - reach >= lo) and np.all(q + reach <= hi)
        checked += len(leaf)
        up = parent[node] != EMPTY
        leaf, below, node = leaf[up], node[up], parent[node[up]].astype(np.int64)
    assert checked > 10 * len(p0)


@wp.kernel
def exit_vs_brute_kernel(g: CurveGeometry, n: int, o: wp.array[wp.vec3], d: wp.array[wp.vec3], out: wp.array[wp.vec4],
                         shadow: wp.array[wp.vec2]):
    """Camera ray, then from its fibre's axis an exit ray in a random direction: the BVH's
    closest hit against every segment tested, with the same ignore rule; and
    any-hit over [0, t_max) of the same ray, t_max drawn either side of the nearest hit."""
    i = wp.tid()
    out[i] = wp.vec4(-1.0)
    shadow[i] = wp.vec2(-1.0)
    hit = curves_closest_hit(g, o[i], d[i], 0.0, 1.0e30, -1, 0.0)
    if hit.seg < 0:
        return
    st = wp.rand_init(11, i)
    wi = wp.sample_unit_sphere_surface(st)
    t_max = wp.randf(st, 0.0, 0.2)
    nxt = curves_closest_hit(g, hit.axis, wi, 0.0, 1.0e30, hit.seg, 2.0 * hit.radius)
    best = float(1.0e30)
    for s in range(n):
        r = segment_entry(g, s, hit.axis, wi)
        if r[0] >= 0.0 and r[0] < best and (r[0] >= 2.0 * hit.radius or g.strand[s] != hit.strand):
            best = r[0]
    out[i] = wp.vec4(nxt.t, float(nxt.seg), best, 1.0)
    blocked = curves_any_hit(g, hit.axis, wi, 0.0, t_max, hit.seg, 2.0 * hit.radius)
    shadow[i] = wp.vec2(float(blocked), float(best < t_max))


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("from_leaf", [1, 0])
def test05b_exit_rays_in_dense_hair_match_brute_force(from_leaf, device):
    """Dense hair: exit rays traversed from their segment's leaf upwards (from_leaf 1) or from
    the root (0) find the same closest fibre as brute force, whether it is near (within 8
    diameters), farther or absent; and the same any-hit answers for shadow rays from there."""
    c = hair_on_sphere(400, style="curly", width_root=0.01, width_tip=0.01, seed=8)
    seg = curves_to_segments([c])
    bvh = CurveBVH(seg, device, split_aspect=8.0)
    bvh.from_leaf = from_leaf
    rng = np.random.default_rng(9)
    o = np.array([0.0, 0.5, 4.0]) + rng.uniform(-1.0, 1.0, (3000, 3)) * [1, 1, 0]
    d = np.array([0.0, 0.0, -1.0]) + rng.normal(0, 0.05, (3000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    g = bvh.geometry
    out = wp.empty(len(o), dtype=wp.vec4, device=device)
    sh = wp.empty(len(o), dtype=wp.vec2, device=device)
    wp.launch(exit_vs_brute_kernel, len(o), [g, len(bvh.segments.p0), wp.array(o.astype(np.float32), dtype=wp.vec3, device=device),
                                             wp.array(d.astype(np.float32), dtype=wp.vec3, device=device), out, sh], device=device)
    t, s, ref, valid = out.numpy().T
    v = valid > 0
    hit_ref = ref < 1e30
    near = hit_ref & (ref < 8.0 * 2 * 0.005)  # found by the first pass (8 diameters)
    print(f"exit rays {v.sum()}, hitting {hit_ref[v].mean():.2f}, near {near[v].mean():.2f}")
    assert v.sum() > 500 and near[v].mean() > 0.05 and (v & hit_ref & ~near).sum() > 50 and (v & ~hit_ref).sum() > 50
    assert np.array_equal(s[v] >= 0, hit_ref[v])
    assert np.allclose(t[v & hit_ref], ref[v & hit_ref], rtol=0, atol=1e-6)
    got, want = sh.numpy().T
    ok = want >= 0
    assert ok.sum() > 500 and 0.1 < want[ok].mean() < 0.9
    assert np.array_equal(got[ok], want[ok])


@wp.kernel
def exit_kernel(g: CurveGeometry, o: wp.array[wp.vec3], d: wp.array[wp.vec3], seed: int, out: wp.array[wp.vec2]):
    i = wp.tid()
    hit = curves_closest_hit(g, o[i], d[i], 0.0, 1.0e30, -1, 0.0)
    out[i] = wp.vec2(-1.0, 0.0)
    if hit.seg >= 0:
        st = wp.rand_init(seed, i)
        wi = wp.sample_unit_sphere_surface(st)
        nxt = curves_closest_hit(g, hit.axis, wi, 0.0, 1.0e30, hit.seg, 2.0 * hit.radius)
        out[i] = wp.vec2(nxt.t, 0.0)
        if nxt.seg >= 0 and nxt.strand == hit.strand:
            out[i] = wp.vec2(nxt.t, 2.0 * hit.radius)


def test06_exit_rays_do_not_rehit_their_own_fibre():
    c = hair_on_sphere(1, style="curly", length=0.6, seed=5)
    bvh = CurveBVH.from_curves([c], DEVICE)
    tip = c.points[len(c.points) // 2]
    rng = np.random.default_rng(6)
    o = tip + np.array([0.0, 0.0, 3.0]) + rng.uniform(-0.05, 0.05, (2000, 3))
    d = (tip - o) / np.linalg.norm(tip - o, axis=1, keepdims=True)
    out = wp.empty(len(o), dtype=wp.vec2, device=DEVICE)
    wp.launch(exit_kernel, len(o), [bvh.geometry, wp.array(o.astype(np.float32), dtype=wp.vec3, device=DEVICE),
                                    wp.array(d.astype(np.float32), dtype=wp.vec3, device=DEVICE), 7, out], device=DEVICE)
    t, own = out.numpy().T
    same = own > 0
    assert np.all(t[same] >= own[same])  # any re-hit of the strand is farther than its diameter


def test07_generated_hair_round_trips_through_usd(tmp_path):
    from pxr import Usd, UsdGeom, UsdShade

    c = hair_on_sphere(200, style="curly", seed=1)
    r = np.linalg.norm(c.points.reshape(200, -1, 3), axis=2)
    assert np.allclose(r[:, 0], 1.0, atol=1e-5) and np.all(r[:, 1:] > 1.0)  # rooted on, and outside, the head
    path = str(tmp_path / "hair.usda")
    write_hair_usd(path, c)
    stage = Usd.Stage.Open(path)
    curves = UsdGeom.BasisCurves(stage.GetPrimAtPath("/World/Hair"))
    assert curves.GetTypeAttr().Get() == "cubic" and curves.GetBasisAttr().Get() == "catmullRom"
    assert np.array_equal(np.array(curves.GetCurveVertexCountsAttr().Get()), c.vertex_counts)
    assert np.allclose(np.array(curves.GetPointsAttr().Get()), c.points)
    mat = UsdShade.MaterialBindingAPI(curves.GetPrim()).ComputeBoundMaterial()[0]
    assert UsdShade.Shader(stage.GetPrimAtPath(str(mat.GetPath()) + "/Shader")).GetIdAttr().Get() == "warp:hair"
