"""Cross-check against Mitsuba 3 (benchmarks/peers): our reference PT and Mitsuba agree within
their combined noise on every converted bundled scene. Skipped without mitsuba (CI installs
only the `test` extra). Tiny images, CPU, direct lighting (our max_depth 1 = Mitsuba's 2).

Noise: ours from render_pt's per-pixel variance of the mean, Mitsuba's from the spread of
independent seeds. Statistics are over 8x8-pixel blocks and the whole image; block sums keep the heavy-tailed
per-pixel noise (soft shadow edges, light silhouettes) close enough to normal for a z test.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

mi_pkg = pytest.importorskip("mitsuba")

from benchmarks.peers import import_mitsuba  # noqa: E402

try:
    mi = import_mitsuba()
except ImportError as e:  # mitsuba installed but no JIT backend (e.g. no libLLVM)
    pytest.skip(str(e), allow_module_level=True)

import usd_scenes  # noqa: E402
from benchmarks.peers import methods as peer_methods  # noqa: E402  (registers the mitsuba-* methods)
from benchmarks.peers import mitsuba as pm  # noqa: E402
from usd_scenes.render import RenderOptions, render_with_stats  # noqa: E402

DATA = Path(usd_scenes.default_scene_path()).parent
RES = 16
LAMBERT = ["lambert_rect", "lambert_disk", "lambert_sphere", "shadow_box", "mesh_light", "dome", "dome_texture"]
GGX = ["default", "unoccluded"]
Z_MAX = 5.0  # |z| per statistic (5 per scene); variance estimates have finite dof, so not 4


def ours(scene, spp: int) -> tuple[np.ndarray, np.ndarray]:
    opts = RenderOptions(spp=spp, max_depth=1, device="cpu", resolution=(RES, RES), seed=7)
    img, stats = render_with_stats(scene, "pt", opts)
    return img.astype(np.float64), stats["_variance_of_mean"].astype(np.float64)


def theirs(scene, spp: int, runs: int = 16) -> tuple[np.ndarray, np.ndarray]:
    s = mi.load_dict(pm.convert(scene, RES, RES, spp, max_depth=1))
    imgs = np.stack([pm.render(s, spp, seed=11 + k) for k in range(runs)]).astype(np.float64)
    return imgs.mean(0), imgs.var(0, ddof=1) / runs


def camera_hits(scene, n: int = 4):
    """(Mitsuba scene, SurfaceInteraction) of n x n sub-pixel camera rays per pixel; the scene
    is returned so it outlives the lazily evaluated interaction that points into it."""
    s = mi.load_dict(pm.convert(scene, RES, RES, 1))
    iy, ix, sy, sx = np.meshgrid(np.arange(RES), np.arange(RES), np.arange(n), np.arange(n), indexing="ij")
    fx, fy = (ix + (sx + 0.5) / n) / RES, (iy + (sy + 0.5) / n) / RES
    pos = mi.Point2f(fx.ravel().astype(np.float32), fy.ravel().astype(np.float32))
    ray, _ = s.sensors()[0].sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
    return s, s.ray_intersect(ray)


def light_pixels(scene) -> np.ndarray:
    """Pixels where the camera sees an analytic light. Ours are not geometry: the ray goes on
    and adds what lies behind; Mitsuba's are opaque shapes. A semantic difference, masked."""
    _keep, si = camera_hits(scene)
    hit = np.asarray(si.is_valid() & si.shape.is_emitter() & ~si.shape.is_mesh())
    return hit.reshape(RES, RES, -1).any(-1)


def blocks(x: np.ndarray, k: int = 8) -> np.ndarray:
    """Sums over k x k pixel blocks and channels (variances add the same way)."""
    h, w = x.shape[:2]
    return x.reshape(h // k, k, w // k, k, -1).sum((1, 3, 4)).ravel()


def z_scores(a, va, b, vb, mask=None) -> np.ndarray:
    """z of the difference per block and over the image, pixels in `mask` left out."""
    keep = 1.0 if mask is None else (~mask)[..., None].astype(np.float64)
    a, va, b, vb = a * keep, va * keep, b * keep, vb * keep
    d = np.append(blocks(a - b), (a - b).sum())
    v = np.append(blocks(va + vb), (va + vb).sum())
    return d / np.sqrt(np.maximum(v, 1e-30))


def without_specular(scene):
    s = copy.deepcopy(scene)
    for m in s.materials:
        m.f0 = (0.0, 0.0, 0.0)
    return s


def smith_slack(scene) -> np.ndarray:
    """Per pixel, max over 4x4 sub-pixel camera rays of L/(1+L), L = Smith Lambda of the view
    direction at the primary hit, for the largest alpha of any specular material. Separable
    G1(wo)G1(wi) >= (1+L(wo)+L(wi)) / ((1+L(wo))(1+L(wi))) * G2 >= G2 / (1+L(wo)), so Mitsuba's
    direct specular is in [ours * (1 - slack), ours] pixel by pixel."""
    import drjit as dr

    alpha = max(max(m.alpha_x, m.alpha_y) for m in scene.materials if max(m.f0) > 0)
    _keep, si = camera_hits(scene)
    w = si.wi  # local shading frame, +Z the shading normal
    t2 = dr.maximum(1.0 - w.z * w.z, 0.0) / dr.maximum(w.z * w.z, 1e-14)
    lam = 0.5 * (dr.sqrt(1.0 + alpha * alpha * t2) - 1.0)
    k = np.where(np.asarray(si.is_valid()), np.asarray(lam / (1.0 + lam)), 0.0)
    return k.reshape(RES, RES, -1).max(-1)[..., None]


def test_01_every_bundled_scene_converts():
    for path in sorted(DATA.glob("*.usda")):
        scene = usd_scenes.load(str(path))
        assert pm.unmappable(scene) == [], path.name
        assert isinstance(mi.load_dict(pm.convert(scene, 8, 8, 1)), mi.Scene), path.name


@pytest.mark.parametrize("name", LAMBERT)
def test_02_lambert_scene_agrees_within_noise(name):
    scene = usd_scenes.load(str(DATA / f"{name}.usda"))
    z = z_scores(*theirs(scene, 16), *ours(scene, 256), light_pixels(scene))
    assert np.abs(z).max() < Z_MAX, f"{name}: max |z| {np.abs(z).max():.2f}, image z {z[-1]:.2f}"


@pytest.mark.parametrize("name", GGX)
def test_03_ggx_scene_without_specular_agrees(name):
    scene = without_specular(usd_scenes.load(str(DATA / f"{name}.usda")))
    z = z_scores(*theirs(scene, 16), *ours(scene, 256), light_pixels(scene))
    assert np.abs(z).max() < Z_MAX, f"{name}: max |z| {np.abs(z).max():.2f}"


@pytest.mark.parametrize("name", GGX)
def test_04_ggx_scene_within_the_smith_g_bound(name):
    """Mitsuba <= ours, and >= ours - slack * (our specular part), both within noise."""
    scene = usd_scenes.load(str(DATA / f"{name}.usda"))
    a, va = theirs(scene, 16)
    b, vb = ours(scene, 256)
    d, vd = ours(without_specular(scene), 256)
    slack = smith_slack(scene)
    low, vlow = b - slack * (b - d), vb * (1 - slack) ** 2 + vd * slack**2
    lights = light_pixels(scene)
    z_hi, z_lo = z_scores(a, va, b, vb, lights), z_scores(a, va, low, vlow, lights)
    assert z_hi.max() < Z_MAX, f"{name}: Mitsuba brighter than ours, z {z_hi.max():.2f}"
    assert z_lo.min() > -Z_MAX, f"{name}: Mitsuba darker than the Smith bound allows, z {z_lo.min():.2f}"


def test_05_hair_scene_renders_finite():
    scene = usd_scenes.load(str(DATA / "hair_small.usda"))
    img = pm.render(mi.load_dict(pm.convert(scene, RES, RES, 4)), 4)
    assert np.isfinite(img).all() and img.mean() > 0


def test_06_hair_furnace_agrees_with_hair_pt():
    """sigma_a = 0 hair and a white head under a unit dome: both renderers must return the
    dome's radiance (1) on every pixel, up to noise. (Before the converter made surface BSDFs
    two-sided, Mitsuba gave 0.72 here: its BSDFs are black from behind, ours are not.)"""
    from warp_hair.methods import hair_depth

    scene = usd_scenes.load(str(DATA / "hair_furnace.usda"))
    opts = RenderOptions(spp=64, max_depth=1, device="cpu", resolution=(RES, RES), seed=7)
    img, stats = render_with_stats(scene, "hair-pt", opts)
    s = mi.load_dict(pm.convert(scene, RES, RES, 16, max_depth=hair_depth(opts)))
    theirs_img = np.stack([pm.render(s, 16, seed=11 + k) for k in range(4)]).mean(0)
    # Per-sample spread of a furnace pixel is a few 0.1; means over 256 pixels x 64 samples
    # carry ~1e-3 of noise, so 1 % is 10 sigma of room and far below the 28 % the bug gave.
    assert abs(img.mean() - 1.0) < 0.01
    assert abs(theirs_img.mean() - 1.0) < 0.01
    assert abs(theirs_img.mean() - img.mean()) < 0.01


def test_07_isolated_render_is_the_in_process_render():
    """extra["isolate"] renders in a child process (benchmarks/peers/isolated.py): same scene,
    spp and seed, so the same image; the stats say it was isolated."""
    assert peer_methods.mi is not None
    scene = usd_scenes.load(str(DATA / "hair_small.usda"))
    a, _ = render_with_stats(scene, "mitsuba-path", RenderOptions(spp=4, seed=3, device="cpu", resolution=(RES, RES)))
    b, st = render_with_stats(scene, "mitsuba-path", RenderOptions(spp=4, seed=3, device="cpu", resolution=(RES, RES),
                                                                   extra={"isolate": True}))
    assert st["isolated"] and st["stages"]["render"] > 0
    np.testing.assert_allclose(np.asarray(b), np.asarray(a), rtol=1e-5, atol=1e-6)


def test_08_isolated_render_skips_an_unmappable_scene():
    """A scene the converter cannot map is skipped with its reason (NaN image), in the child
    process as in this one, not raised."""
    scene = copy.deepcopy(usd_scenes.load(str(DATA / "hair_small.usda")))
    scene.curves[0].basis = "hermite"
    for extra in ({}, {"isolate": True}):
        with pytest.warns(UserWarning, match="hermite"):
            img, st = render_with_stats(scene, "mitsuba-path", RenderOptions(spp=1, device="cpu", resolution=(RES, RES), extra=extra))
        assert np.isnan(np.asarray(img)).all() and "hermite" in st["skipped"]["mitsuba"]
