"""hair-pt (warp_hair.pathtrace): one property per test, CPU, tiny images.

The first render compiles warp_hair.pathtrace (~30 s on one CPU core); every later test
reuses it, so the file stays well under a minute and a half from a cold kernel cache.
"""

from __future__ import annotations

import numpy as np
import pytest

import usd_scenes
import warp as wp
from usd_scenes.device import SceneData, upload
from usd_scenes.render import RenderOptions, render_with_stats
from warp_hair.bundled_scenes import load_bundled
from warp_hair.curves import CurveGeometry, segment_entry
from warp_hair.hair_device import HairData, upload_hair
from warp_hair.path_vertex import occluded
from warp_hair.pathtrace import hair_pixel_mean

DATA = usd_scenes.default_scene_path().rsplit("/", 1)[0]
RES = (32, 24)


def _render(scene, spp=8, seed=0, beta=5, res=RES, **extra):
    return render_with_stats(scene, "hair-pt", RenderOptions(spp=spp, seed=seed, device="cpu", resolution=res,
                                                             beta=beta, extra=extra))


@pytest.fixture(scope="module")
def furnace():
    return load_bundled("hair_furnace", width_scale=4.0)  # thicker fibres: more hair pixels, more scattering


@pytest.fixture(scope="module")
def small():
    return load_bundled("hair_small", width_scale=3.0)


def test01_furnace_hair_pixels_equal_dome(furnace):
    """sigma_a = 0 fibres on a white Lambertian head under a dome of radiance 1: every pixel
    converges to 1; on hair pixels the mean is 1 within 4 standard errors (and 3 %)."""
    img, st = _render(furnace, spp=32)
    mean, se, n = hair_pixel_mean(img, st)
    assert n >= 30
    assert abs(mean - 1.0) < max(4 * se, 1e-3) and abs(mean - 1.0) < 0.03, (mean, se)
    assert abs(img.mean() - 1.0) < 0.01


def test02_furnace_paths_are_deep_and_never_rouletted(furnace):
    """Throughput stays 1 in the furnace, so Russian roulette must never end a path, and the
    default depth (100) lets some paths scatter more than 8 times."""
    _, st = _render(furnace, spp=8)
    hist = np.asarray(st["path_length_histogram"])
    assert st["max_depth"] >= 100 and st["rr_kills"] == 0
    assert hist.sum() == RES[0] * RES[1] * 8 and hist[9:].sum() > 0


def test03_double_spp_halves_variance(furnace):
    """Variance of the pixel mean, averaged over the image: 2x spp gives 1/2 (within 15 %)."""
    _, a = _render(furnace, spp=16)
    _, b = _render(furnace, spp=32, seed=1)
    ratio = a["_variance_of_mean"].mean() / b["_variance_of_mean"].mean()
    assert 1.7 < ratio < 2.3, ratio


def test04_e_is_l_minus_l_prime_from_the_same_path(small):
    """E and L' are accumulated separately in the kernel; L - L' - E is float rounding only."""
    img, st = _render(small, spp=8, beta=1)
    lp, e = st["_L_prime"], st["_E"]
    assert np.all(e >= 0) and np.all(lp >= 0) and e.mean() > 1e-3
    assert np.max(np.abs(img - lp - e) / (1e-3 + img)) < 1e-5


def test05_beta_at_max_depth_leaves_no_e_and_beta_0_only_visible_emitters(small):
    img, st = _render(small, spp=4, beta=100)
    assert np.all(st["_E"] == 0.0) and np.array_equal(st["_L_prime"], img)
    img0, st0 = _render(small, spp=4, beta=0)
    assert np.array_equal(img0, img)  # beta only sorts contributions; the paths are the same
    covered = st0["_hair_coverage"] == 1.0  # every camera ray hit a fibre: nothing seen directly
    assert covered.sum() > 0 and np.all(st0["_L_prime"][covered] == 0.0)


@wp.kernel
def occlusion_kernel(scene: SceneData, hair: HairData, o: wp.array[wp.vec3], d: wp.array[wp.vec3], dist: wp.array[float],
                     seg: wp.array[int], ignore_t: wp.array[float], out: wp.array[int]):
    i = wp.tid()
    out[i] = wp.where(occluded(scene, hair, o[i], d[i], dist[i], seg[i], ignore_t[i]), 1, 0)


@wp.kernel
def occlusion_reference_kernel(scene: SceneData, g: CurveGeometry, n: int, o: wp.array[wp.vec3], d: wp.array[wp.vec3],
                               dist: wp.array[float], seg: wp.array[int], ignore_t: wp.array[float], out: wp.array[int]):
    """Every segment tested (no tree), then Warp's own mesh query; the same interval and
    self-intersection rule as a shadow ray."""
    i = wp.tid()
    t_max = wp.where(dist[i] >= 1.0e30, 1.0e30, dist[i] * (1.0 - 1.0e-5))
    own = g.strand[seg[i]]
    hit = int(0)
    for s in range(n):
        t = segment_entry(g, s, o[i], d[i])[0]
        if t >= 0.0 and t < t_max and (t >= ignore_t[i] or g.strand[s] != own):
            hit = 1
    if wp.mesh_query_ray_anyhit(scene.mesh, o[i], d[i], t_max):
        hit = 1
    out[i] = hit


def test05b_shadow_rays_match_brute_force(small):
    """`occluded` (fibres first, then the head mesh) against every segment tested one by one plus
    the mesh query, for rays leaving random fibres as shadow rays do: towards a far light, and up
    to a finite distance."""
    ds, hair = upload(small, "cpu"), upload_hair(small, "cpu")
    sg = hair.bvh.segments
    rng = np.random.default_rng(11)
    n = 600
    s = rng.integers(0, len(sg.p0), n)
    o = sg.p0[s] + rng.uniform(0, 1, (n, 1)) * (sg.p1[s] - sg.p0[s])
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    dist = np.where(rng.random(n) < 0.5, 1.0e30, rng.uniform(0.01, 1.0, n))
    ign = 2.0 * np.maximum(sg.r0[s], sg.r1[s])
    arrs = [wp.array(x.astype(t), dtype=dt, device="cpu") for x, t, dt in
            ((o, np.float32, wp.vec3), (d, np.float32, wp.vec3), (dist, np.float32, float), (s, np.int32, int), (ign, np.float32, float))]
    got, ref = (wp.zeros(n, dtype=int, device="cpu") for _ in range(2))
    wp.launch(occlusion_kernel, n, [ds.data, hair.data, *arrs, got], device="cpu")
    wp.launch(occlusion_reference_kernel, n, [ds.data, hair.bvh.geometry, len(sg.p0), *arrs, ref], device="cpu")
    got, ref = got.numpy(), ref.numpy()
    assert 0.2 < ref.mean() < 0.95, ref.mean()  # both blocked and free rays
    assert np.array_equal(got, ref)


def test06_deterministic_with_a_seed(small):
    a, _ = _render(small, spp=2, seed=7)
    b, _ = _render(small, spp=2, seed=7)
    c, _ = _render(small, spp=2, seed=8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test06b_path_regeneration_changes_no_sample(small):
    """Several samples per launch (a lane starts its next path when one ends) give exactly the
    image, E and path-length histogram of one sample per launch."""
    a, sa = _render(small, spp=6, samples_per_launch=1)
    b, sb = _render(small, spp=6, samples_per_launch=4)  # launches of 4 and 2 samples
    assert np.array_equal(a, b) and np.array_equal(sa["_E"], sb["_E"])
    assert sa["path_length_histogram"] == sb["path_length_histogram"] and sa["rays"] == sb["rays"]
    assert max(i for i, c in enumerate(sa["path_length_histogram"]) if c) >= 3  # paths of unequal length


@pytest.mark.parametrize("name", ["small", "furnace"])
@pytest.mark.parametrize("tracer", ["wavefront", "wavefront-fused", "wavefront-sorted"])
def test06c_wavefront_tracer_gives_the_megakernels_image(name, tracer, request):
    """One kernel per stage (warp_hair.wavefront) runs the same paths with the same seeds:
    image, L', E, variance, histogram and ray count are equal."""
    scene = request.getfixturevalue(name)
    a, sa = _render(scene, spp=5, samples_per_launch=2)
    b, sb = _render(scene, spp=5, tracer=tracer)
    assert np.array_equal(a, b) and a.mean() > 0
    for k in ("_L_prime", "_E", "_variance_of_mean", "_hair_coverage"):
        assert np.array_equal(sa[k], sb[k]), k
    assert sa["path_length_histogram"] == sb["path_length_histogram"] and sa["rays"] == sb["rays"]
    assert sb["waves"] >= 5 * 2  # at least two vertices for each of 5 samples in a row


def _morton_key(o, d, lo, inv):
    q = np.clip(((o - lo) * inv * 511.0).astype(np.float32), 0, 511).astype(np.int64)
    m = np.zeros(len(o), np.int64)
    for b in range(9):
        for a in range(3):
            m |= ((q[:, a] >> b) & 1) << (3 * b + a)
    octant = (d[:, 0] < 0) | ((d[:, 1] < 0) << 1) | ((d[:, 2] < 0) << 2)
    return (octant.astype(np.int64) << 27) | m


def test06e_ray_order_sorts_the_queue_by_octant_and_morton_code():
    """wavefront-sorted's keys against a bit-by-bit numpy Morton code, and the queue after the
    sort holds the same slots in key order."""
    import warp as wp

    from warp_hair.path_vertex import PathState
    from warp_hair.wavefront import wf_sort_keys

    rng = np.random.default_rng(3)
    n = 257
    o = rng.uniform(-1.2, 2.2, (n, 3)).astype(np.float32)  # some outside the box: clamped
    d = rng.normal(size=(n, 3)).astype(np.float32)
    lo, ext = np.array([-1.0, 0.0, 0.5], np.float32), np.array([2.0, 1.5, 1.0], np.float32)
    states = [PathState() for _ in range(n)]
    for st, oi, di in zip(states, o, d):
        st.o, st.d = wp.vec3(*oi.tolist()), wp.vec3(*di.tolist())
    sa = wp.array(states, dtype=PathState, device="cpu")
    perm = rng.permutation(n).astype(np.int32)
    q = wp.array(np.concatenate([perm, np.zeros(n, np.int32)]), dtype=wp.int32, device="cpu")
    keys = wp.empty(2 * n, dtype=wp.int32, device="cpu")
    wp.launch(wf_sort_keys, dim=n, device="cpu", inputs=[q, sa, wp.vec3(*lo.tolist()), wp.vec3(*(1.0 / ext).tolist()), keys])
    want = _morton_key(o, d, lo, (1.0 / ext).astype(np.float32))
    assert np.array_equal(keys.numpy()[:n], want[perm])
    wp.utils.radix_sort_pairs(keys, q, n)
    k, s = keys.numpy()[:n], q.numpy()[:n]
    assert np.all(np.diff(k) >= 0) and np.array_equal(np.sort(s), np.arange(n)) and np.array_equal(k, want[s])
    assert len(np.unique(k >> 27)) == 8  # every octant occurs


def test06d_unknown_tracer_is_an_error(small):
    with pytest.raises(ValueError, match="tracer 'fast'"):
        _render(small, spp=1, tracer="fast")


def test07_no_nan_at_roughness_clamps_on_curly_hair():
    s = load_bundled("hair_curly", width_scale=3.0)
    for m in s.materials:
        if m.hair:
            m.hair.update(beta_m=0.0, beta_n=0.0, alpha=0.0)  # clamped to 0.01 by the BSDF
    img, st = _render(s, spp=4)
    assert st["rejected_samples"] == 0 and np.all(np.isfinite(img)) and img.mean() > 0


@pytest.mark.parametrize("tracer", ["megakernel", "wavefront"])
def test08_cli_renders_the_bundled_scene(tmp_path, capsys, tracer):
    import json

    from usd_scenes.cli import main

    out = tmp_path / "hair.exr"
    rc = main([f"{DATA}/hair_small.usda", "-o", str(out), "--method", "hair-pt", "--resolution", "16", "12",
               "--spp", "2", "--device", "cpu", "--json", "--no-preview", "--tracer", tracer])
    summary = json.loads(capsys.readouterr().out)
    assert rc == 0 and out.exists() and summary["method"] == "hair-pt" and summary["max_depth"] == 100
    assert {"curve_bvh", "compile", "path_trace"} <= set(summary["stages"])

