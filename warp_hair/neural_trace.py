"""The hair path tracer as hair-neural's `trace_fn` (warp_hair.online's contract), plus the
warm-up sampler and the per-record launches NRC (warp_hair.nrc) needs. No torch here.

One kernel writes one record per path, not an accumulator: L' (depth <= beta), E (depth >
beta) and the recorded hit (PathResult.x1/w1/t1/thr1) of that same path. Both learned methods
use it:
  - hair-neural: record the primary hit (bounce 0); all pixels with max_depth = beta give L',
    the training pixels with the full depth give L' and E of one path.
  - NRC: record bounce beta (the vertex a beta-truncated path ends on) and its throughput;
    training records bounce j with the split at beta = j, so E / thr1 is the radiance the
    path scatters from that vertex (see nrc.py).
RNG: rand_init(seed, pixel * spp + sample) with the camera jitter first, exactly as
hair_pt_kernel draws it, so a record's path is the path hair-pt traces for that sample.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from warp_ltc.camera import CameraData, camera_data, camera_ray_dir
from usd_scenes.device import SceneData
from .hair_device import DeviceHair, HairData
from .path_vertex import HIT_HAIR, HIT_MISS, PathParams, PathResult, trace_path

MODE_NEURAL = wp.constant(0)  # residual = E, mask = primary hit is a fibre
MODE_NRC = wp.constant(1)  # residual = E / thr1 (radiance leaving the vertex), mask = a vertex was reached
WARMUP_SALT = 0x6C8E9CF5  # the warm-up's random stream, apart from the frames'


@wp.func
def camera_path(scene: SceneData, hair: HairData, cam: CameraData, prm: PathParams, d: wp.vec3, rng: wp.uint32) -> PathResult:
    cos_f = wp.dot(d, cam.forward)
    return trace_path(scene, hair, prm, cam.origin + (cam.near / cos_f) * d, d, (cam.far - cam.near) / cos_f, rng)


@wp.func
def write_record(r: PathResult, i: int, mode: int, radiance: wp.array[wp.vec3], residual: wp.array[wp.vec3],
                 position: wp.array[wp.vec3], direction: wp.array[wp.vec3], tangent: wp.array[wp.vec3],
                 mask: wp.array[wp.int32], weight: wp.array[wp.vec3]):
    radiance[i] = r.lp
    position[i] = r.x1
    direction[i] = r.w1
    t = r.t1
    if wp.length(t) > 0.0:
        t = wp.normalize(t)
    tangent[i] = t
    weight[i] = r.thr1
    if mode == MODE_NEURAL:
        residual[i] = r.e
        mask[i] = wp.where(r.first == HIT_HAIR, 1, 0)
    else:
        # 0/0 in a channel the path could not carry is NaN: the trainer drops and counts it.
        residual[i] = wp.cw_div(r.e, r.thr1)
        mask[i] = wp.where(r.kind1 != HIT_MISS, 1, 0)


@wp.kernel
def trace_records_kernel(
    scene: SceneData, hair: HairData, cam: CameraData, prm: PathParams, width: int, height: int,
    spp: int, sample: int, seed: int, pixels: wp.array[wp.int32], use_pixels: int, mode: int,
    radiance: wp.array[wp.vec3], residual: wp.array[wp.vec3], position: wp.array[wp.vec3],
    direction: wp.array[wp.vec3], tangent: wp.array[wp.vec3], mask: wp.array[wp.int32], weight: wp.array[wp.vec3],
):
    """All pixels (use_pixels 0): record i + j*n is pixel i's sample `sample + j` (n = width *
    height), so one launch traces several samples per pixel. Given pixels: record i is pixels[i]
    at `sample`; NRC's training stacks splits of the same path: record i + j*m records bounce j
    with beta = j (prm.record < 0)."""
    i = wp.tid()
    m = wp.where(use_pixels != 0, pixels.shape[0], width * height)
    pix = i % m
    s = sample
    if use_pixels != 0:
        pix = pixels[pix]
    else:
        s = sample + i // m
    p = PathParams()
    p.max_depth = prm.max_depth
    p.rr_start = prm.rr_start
    p.beta = prm.beta
    p.record = prm.record
    if prm.record < 0:
        p.record = i // m
        p.beta = i // m
    rng = wp.rand_init(seed, pix * spp + s)
    d = camera_ray_dir(cam, float(pix % width) + wp.randf(rng), float(pix // width) + wp.randf(rng), width, height)
    r = camera_path(scene, hair, cam, p, d, rng)
    write_record(r, i, mode, radiance, residual, position, direction, tangent, mask, weight)


@wp.kernel
def warmup_kernel(
    scene: SceneData, hair: HairData, cam: CameraData, prm: PathParams, targets: wp.array[wp.vec3], seed: int, mode: int,
    radiance: wp.array[wp.vec3], residual: wp.array[wp.vec3], position: wp.array[wp.vec3],
    direction: wp.array[wp.vec3], tangent: wp.array[wp.vec3], mask: wp.array[wp.int32], weight: wp.array[wp.vec3],
):
    """A full camera path aimed at a point sampled on the curves; records outside the view get
    mask 0. The recorded hit is whatever the camera sees there (the point or a fibre in front)."""
    i = wp.tid()
    d = wp.normalize(targets[i] - cam.origin)
    cf = wp.dot(d, cam.forward)
    sx = wp.dot(d, cam.right) / (wp.dot(cam.right, cam.right) * cf)
    sy = wp.dot(d, cam.up) / (wp.dot(cam.up, cam.up) * cf)
    rng = wp.rand_init(seed, i)
    r = camera_path(scene, hair, cam, prm, d, rng)
    write_record(r, i, mode, radiance, residual, position, direction, tangent, mask, weight)
    if cf <= 0.0 or wp.abs(sx) > 1.0 or wp.abs(sy) > 1.0:
        mask[i] = 0


# ------------------------------------------------------------------------------ host API

class Records:
    """Per-record device buffers (n of each), reused from call to call."""

    def __init__(self, n: int, device):
        v3 = lambda: wp.zeros(n, dtype=wp.vec3, device=device)  # noqa: E731
        self.radiance, self.residual, self.weight = v3(), v3(), v3()
        self.position, self.direction, self.tangent = v3(), v3(), v3()
        self.mask = wp.zeros(n, dtype=wp.int32, device=device)

    def outputs(self) -> list:
        return [self.radiance, self.residual, self.position, self.direction, self.tangent, self.mask, self.weight]

    def features(self):
        from .trainer import HitFeatures  # a dataclass; importing trainer imports torch (caller has it)

        return HitFeatures(self.position, self.direction, self.tangent)


class HairTracer:
    """trace_fn over the hair path tracer for one camera and image size (see online.TraceFn)."""

    def __init__(self, dscene, hair: DeviceHair, camera, width: int, height: int, spp: int,
                 max_depth: int, rr_start: int, mode: int = 0):
        self.dscene, self.hair = dscene, hair
        self.device = dscene.device
        self.cam = camera_data(camera, width, height)
        self.width, self.height, self.spp = int(width), int(height), int(spp)
        self.max_depth, self.rr_start, self.mode = int(max_depth), int(rr_start), int(mode)
        self.records: dict[object, Records] = {}  # "all", or the slot of a pixel-list call
        self._no_pixels = wp.zeros(1, dtype=wp.int32, device=self.device)
        self.rays_launched = 0  # paths traced (all pixels + training), for the stats

    def params(self, max_depth: int, beta: int, record: int) -> PathParams:
        p = PathParams()
        p.max_depth, p.beta, p.rr_start, p.record = int(max_depth), int(beta), self.rr_start, int(record)
        return p

    def launch(self, prm: PathParams, pixels: wp.array | None, seed: int, sample: int, copies: int = 1,
               slot: int = 0) -> Records:
        """copies: samples per pixel (all pixels) or bounce splits per path (pixels given); slot:
        which buffer set a pixel-list call writes (online.TrainAhead keeps several in flight)."""
        n = (self.width * self.height if pixels is None else pixels.shape[0]) * copies
        key = "all" if pixels is None else int(slot)
        out = self.records.get(key)
        if out is None or out.mask.shape[0] != n:  # buffers reused while the size holds
            out = self.records[key] = Records(n, self.device)
        wp.launch(trace_records_kernel, dim=n, device=self.device, inputs=[
            self.dscene.data, self.hair.data, self.cam, prm, self.width, self.height, self.spp, int(sample), int(seed),
            self._no_pixels if pixels is None else pixels, 0 if pixels is None else 1, self.mode,
        ], outputs=out.outputs())
        self.rays_launched += n
        return out

    def __call__(self, beta: int, pixels: wp.array | None, seed: int, sample: int, count: int = 1, slot: int = 0):
        from .online import TraceBatch

        depth = min(int(beta), self.max_depth) if pixels is None else self.max_depth
        r = self.launch(self.params(depth, beta, 0), pixels, seed, sample, count if pixels is None else 1, slot)
        return TraceBatch(r.radiance, r.features(), r.mask, None if pixels is None else r.residual)


def curve_points(hair: DeviceHair, count: int, seed: int) -> np.ndarray:
    """`count` points uniform in length over the fibre axes (host, once, before the first frame)."""
    seg = hair.bvh.segments
    p0, p1 = np.asarray(seg.p0, np.float64), np.asarray(seg.p1, np.float64)
    cdf = np.cumsum(np.linalg.norm(p1 - p0, axis=1))
    rng = np.random.default_rng(seed)
    s = np.minimum(np.searchsorted(cdf, rng.random(count) * cdf[-1], side="right"), len(cdf) - 1)
    u = rng.random((count, 1))
    return (p0[s] + u * (p1[s] - p0[s])).astype(np.float32)


def warmup_records(tracer: HairTracer, count: int, beta: int, seed: int = 0) -> Records:
    """Full paths through `count` points sampled uniformly over the curves; mask marks usable
    records (in view, first hit as the tracer's mode needs). Records E split at beta."""
    pts = wp.array(curve_points(tracer.hair, count, seed), dtype=wp.vec3, device=tracer.device)
    out = Records(count, tracer.device)
    wp.launch(warmup_kernel, dim=count, device=tracer.device, inputs=[
        tracer.dscene.data, tracer.hair.data, tracer.cam, tracer.params(tracer.max_depth, beta, 0), pts,
        (seed ^ WARMUP_SALT) & 0x7FFFFFFF, tracer.mode,
    ], outputs=out.outputs())
    wp.synchronize_device(tracer.device)  # torch reads these next, on its own stream (setup, once)
    return out


def compact(records: Records):
    """-> (HitFeatures, targets) of the masked records only (torch indexing; setup, not the loop)."""
    from .trainer import HitFeatures

    keep = wp.to_torch(records.mask) != 0
    pick = lambda a: wp.from_torch(wp.to_torch(a)[keep].contiguous(), dtype=wp.vec3)  # noqa: E731
    return HitFeatures(pick(records.position), pick(records.direction), pick(records.tangent)), pick(records.residual)


def curve_bounds(hair: DeviceHair, scene=None) -> tuple[np.ndarray, np.ndarray]:
    """World box of the fibres (padded by their radius); with `scene`, its meshes too (NRC)."""
    seg = hair.bvh.segments
    pts = [seg.p0, seg.p1]
    if scene is not None:
        pts += [m.points for m in scene.meshes if len(m.points)]
    allp = np.concatenate([np.asarray(p, np.float64).reshape(-1, 3) for p in pts])
    pad = float(max(np.max(seg.r0), np.max(seg.r1)))
    return allp.min(0) - pad, allp.max(0) + pad
