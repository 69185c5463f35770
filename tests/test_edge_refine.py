"""Edge refinement of the camera-ray kernel (warp_ltc/camera_kernel.py, camera_launch.py):
pixels whose k x k rays straddle a geometric edge are reshaded with a finer grid; the others
are untouched."""

import numpy as np

import usd_scenes
from usd_scenes.render import RenderOptions, render_with_stats

RES = (24, 24)


def render(scene, method, spp, refine):
    opts = RenderOptions(spp=spp, max_depth=1, device="cpu", resolution=RES, extra={"edge_refine": refine})
    img, stats = render_with_stats(scene, method, opts)
    return img.astype(np.float64), stats


def test_refined_edge_pixels_approach_the_pixel_integral_and_others_are_unchanged():
    scene = usd_scenes.load(usd_scenes.default_scene_path().replace("default.usda", "shadow_box.usda"))
    coarse, s1 = render(scene, "ltc-shadow", 16, 1)
    fine, s4 = render(scene, "ltc-shadow", 16, 4)
    ref, _ = render(scene, "ltc-shadow", 48 * 48, 1)  # a 48 x 48 grid everywhere: the pixel integral
    assert s1["edge_pixels"] == 0 and s4["edge_pixels"] > 0
    changed = np.any(coarse != fine, axis=-1)
    assert changed.sum() == s4["edge_pixels"]  # exactly the refined pixels differ
    assert s4["camera_rays"] == RES[0] * RES[1] * 16 + s4["edge_pixels"] * 16 * 16
    assert s4["pairs"] > s1["pairs"]  # the fine pass's light pairs are counted too
    err = lambda img: float(np.mean((img[changed] - ref[changed]) ** 2))  # noqa: E731
    assert err(fine) < 0.25 * err(coarse), (err(fine), err(coarse))
    assert np.isfinite(fine).all()


def test_one_ray_per_pixel_has_nothing_to_compare_and_refines_nothing():
    scene = usd_scenes.load(usd_scenes.default_scene_path().replace("default.usda", "shadow_box.usda"))
    a, sa = render(scene, "ltc", 1, 4)
    b, _ = render(scene, "ltc", 1, 1)
    assert sa["edge_pixels"] == 0 and np.array_equal(a, b)


def test_one_ray_per_pixel_compared_with_its_neighbours():
    """edge_neighbours: at one ray per pixel, the pixels whose ray sees another surface than a
    4-neighbour's are reshaded with an N x N grid; the rest keep their one ray's value."""
    scene = usd_scenes.load(usd_scenes.default_scene_path().replace("default.usda", "shadow_box.usda"))
    opts = lambda spp, r, nb: RenderOptions(spp=spp, max_depth=1, device="cpu", resolution=RES,  # noqa: E731
                                            extra={"edge_refine": r, "edge_neighbours": nb})
    one, _ = render_with_stats(scene, "ltc-shadow", opts(1, 1, True))
    fine, st = render_with_stats(scene, "ltc-shadow", opts(1, 16, True))
    ref, _ = render_with_stats(scene, "ltc-shadow", opts(47 * 47, 1, False))  # odd: no grid point in common
    changed = np.any(one != fine, axis=-1)
    assert st["edge_neighbours"] and 0 < st["edge_pixels"] < 0.3 * RES[0] * RES[1]
    assert changed.sum() <= st["edge_pixels"] and st["camera_rays"] == RES[0] * RES[1] + st["edge_pixels"] * 256
    err = lambda img: float(np.mean((img.astype(np.float64) - ref) ** 2))  # noqa: E731
    assert err(fine) < 0.05 * err(one), (err(fine), err(one))
    assert np.isfinite(fine).all()


def test_bad_edge_refine_is_a_clear_error():
    import pytest

    scene = usd_scenes.load(usd_scenes.default_scene_path().replace("default.usda", "shadow_box.usda"))
    with pytest.raises(ValueError, match="edge-refine"):
        render(scene, "ltc", 4, 0)
    opts = RenderOptions(spp=4, max_depth=1, device="cpu", resolution=RES, extra={"edge_neighbours": True})
    with pytest.raises(ValueError, match="edge-neighbours applies at --spp 1"):
        render_with_stats(scene, "ltc-shadow", opts)


def test_slivers_of_a_visible_emitter_are_refined_too():
    """A sphere light seen by the camera: a pixel its outline barely touches may have no coarse
    ray on it (nothing flags it), so the emitter's outline pixels pass the flag to their
    neighbours. Without that, such pixels keep the floor's value (measured: 0.007 for 0.235)."""
    scene = usd_scenes.load(usd_scenes.default_scene_path().replace("default.usda", "lambert_sphere.usda"))
    opts = lambda spp, r: RenderOptions(spp=spp, max_depth=1, device="cpu", resolution=(64, 64),  # noqa: E731
                                        extra={"edge_refine": r})
    fine, st = render_with_stats(scene, "ltc", opts(16, 4))
    ref, _ = render_with_stats(scene, "ltc", opts(32 * 32, 1))
    off = np.abs(fine - ref).max(-1) / np.maximum(ref.max(-1), 0.05)
    assert st["edge_pixels"] > 0 and off.max() < 0.25, off.max()



def test_fine_rays_on_r2_beat_a_regular_grid_of_as_many_rays():
    """The fine pass places its n rays on the R2 sequence: n distinct x and y offsets, so an edge
    along a pixel axis is resolved to about 1/n of a pixel where a regular grid of n rays
    resolves it to 1/sqrt(n). 256 rays in shadow_box's edge pixels, against the path tracer
    (8192 spp, an independent, unbiased pixel integral; measured: 13.8x lower error)."""
    res = (20, 20)
    scene = usd_scenes.load(usd_scenes.default_scene_path().replace("default.usda", "shadow_box.usda"))
    opts = lambda spp, r, nb: RenderOptions(spp=spp, max_depth=1, device="cpu", resolution=res,  # noqa: E731
                                            extra={"edge_refine": r, "edge_neighbours": nb})
    r2, st = render_with_stats(scene, "ltc-shadow", opts(1, 16, True))
    grid, _ = render_with_stats(scene, "ltc-shadow", opts(256, 1, False))
    one, _ = render_with_stats(scene, "ltc-shadow", opts(1, 1, True))
    ref, _ = render_with_stats(scene, "pt", RenderOptions(spp=8192, max_depth=1, device="cpu", resolution=res, seed=7))
    edge = np.any(one != r2, axis=-1)  # the refined pixels
    err = lambda img: float(np.mean((img[edge].astype(np.float64) - ref[edge]) ** 2))  # noqa: E731
    assert st["edge_pixels"] > 0 and edge.sum() > 20
    assert err(r2) < 0.3 * err(grid), (err(r2), err(grid))



def test_msaa_edge_pixels_match_ray_by_ray_shading():
    """edge_msaa: an edge pixel's fine rays give each surface's coverage; each surface is shaded
    once per pixel quadrant, at its rays' centroid there. Its error against the path tracer
    stays that of shading every ray, for far fewer light integrals. With one slot
    (edge_msaa=1) only the first surface a pixel's rays meet is multisampled and the rays on
    the others take the one-by-one path: still right, with more light pairs."""
    res = (20, 20)
    scene = usd_scenes.load(usd_scenes.default_scene_path().replace("default.usda", "shadow_box.usda"))
    opts = lambda msaa: RenderOptions(spp=1, max_depth=1, device="cpu", resolution=res,  # noqa: E731
                                      extra={"edge_refine": 16, "edge_neighbours": True, "edge_msaa": msaa})
    every, se = render_with_stats(scene, "ltc-shadow", opts(False))
    ref, _ = render_with_stats(scene, "pt", RenderOptions(spp=8192, max_depth=1, device="cpu", resolution=res, seed=7))
    pairs = []
    for slots in (True, 1):
        once, so = render_with_stats(scene, "ltc-shadow", opts(slots))
        edge = np.any(every != once, axis=-1)
        assert so["edge_msaa"] and so["edge_pixels"] == se["edge_pixels"] > 0
        assert edge.sum() <= so["edge_pixels"]  # only the edge pixels are shaded differently
        err = lambda img: float(np.mean((img[edge].astype(np.float64) - ref[edge]) ** 2))  # noqa: E731
        assert err(once) < 1.5 * err(every), (slots, err(once), err(every))
        assert np.isfinite(once).all()
        pairs.append(so["pairs"])
    assert pairs[0] < pairs[1] < 0.5 * se["pairs"], (pairs, se["pairs"])


def rim_outline_errors(scene, img, res: int) -> np.ndarray:
    """Relative errors img / 40 - coverage at the pixels that default.usda's Rim SphereLight
    (radiance 40) partly covers where it is seen against nothing (a neighbour or the pixel has
    a zero channel), the coverage in float64 from 128 x 128 stratified rays a pixel."""
    from warp_ltc.camera import camera_data

    rim = next(l for l in scene.lights if l.path.endswith("Rim"))
    centre, radius = np.asarray(rim.xform, np.float64)[:3, 3], float(rim.radius)
    cam = camera_data(scene.camera, res, res)
    o, right, up, fwd = (np.array(v, np.float64) for v in (cam.origin, cam.right, cam.up, cam.forward))
    dist = np.linalg.norm(centre - o)
    axis = (centre - o) / dist
    # Pixels near the light's image: where the direction to its centre lands, +- its angular size.
    xy = np.array([np.dot(axis, right) / np.dot(right, right), np.dot(axis, up) / np.dot(up, up)]) / np.dot(axis, fwd)
    cx, cy = (xy[0] + 1) * res / 2, (1 - xy[1]) * res / 2
    r_px = radius / dist / np.linalg.norm(up) * res  # generous: the outline is within 2 r_px
    u = (np.arange(128) + 0.5) / 128
    out = []
    for y in range(int(cy - 2 * r_px), int(cy + 2 * r_px) + 1):
        for x in range(int(cx - 2 * r_px), int(cx + 2 * r_px) + 1):
            fx, fy = np.meshgrid(x + u, y + u)
            d = fwd + (2 * fx / res - 1)[..., None] * right + (1 - 2 * fy / res)[..., None] * up
            d /= np.linalg.norm(d, axis=-1, keepdims=True)
            along = d @ (centre - o)
            cov = float((dist ** 2 - along ** 2 < radius ** 2).mean())
            if 0.0 < cov < 1.0 and not img[y - 1:y + 2, x - 1:x + 2].min(-1).min() > 0.0:
                out.append(img[y, x].astype(np.float64) / 40.0 - cov)
    return np.array(out)


def test_msaa_measures_an_emitters_outline_with_more_rays():
    """A multisampled pixel that an emitter's outline crosses takes the emission from EMIT_RAYS
    R2 rays, not its 16 x 16 fine rays: the light's radiance multiplies the coverage error
    (default.usda at 512 x 512: the SphereLight's outline was 3.8e-5 of the image MSE, 6e-7
    after). Where the Rim light is seen against nothing the pixel is its coverage x 40
    (measured at 128 x 128 on 36 pixels: relative rms 0.0059 with the fine rays alone, 0.0008
    now)."""
    res = 128
    scene = usd_scenes.load(usd_scenes.default_scene_path())
    img, _ = render_with_stats(scene, "ltc-shadow", RenderOptions(max_depth=1, device="cpu", resolution=(res, res)))
    err = rim_outline_errors(scene, img, res)
    assert len(err) >= 12 and np.isfinite(img).all()
    assert np.sqrt((err ** 2).mean()) < 0.0025, (len(err), np.sqrt((err ** 2).mean()))


def test_grid_sampling_finds_emitter_slivers_no_coarse_ray_met():
    """With a k x k grid a pixel whose rays all see the light, beside one whose rays all miss
    it, holds the outline (or its neighbour does) where no coarse ray met it: neighbour_edges
    flags both; then the fine pass shades its 12 x 12 R2 rays and outline_emission remeasures
    the emission with EMIT_RAYS. 256 x 256, a 3 x 3 grid (measured: relative rms 0.0015, worst
    0.010; 0.0098 and 0.023 with the fine rays' own emission; 0.026 and 0.15 without
    the neighbour test either, slivers keeping the full radiance 40 or none of it)."""
    res = 256
    scene = usd_scenes.load(usd_scenes.default_scene_path())
    opts = RenderOptions(spp=9, max_depth=1, device="cpu", resolution=(res, res), extra={"edge_refine": 4})
    img, _ = render_with_stats(scene, "ltc-shadow", opts)
    err = rim_outline_errors(scene, img, res)
    assert len(err) >= 40 and np.isfinite(img).all()
    assert np.abs(err).max() < 0.03 and np.sqrt((err ** 2).mean()) < 0.004, (len(err), np.sqrt((err ** 2).mean()), np.abs(err).max())
