"""warp_ltc.visibility: the analytic visible form factor of a rectangle light behind convex
occluders matches an independent float64 Monte Carlo estimate (tests/visibility_cases.py) within
its noise, for random and degenerate configurations; no NaN; flagged (fallback) cases counted.

Statistics: z = (analytic occluded part - MC occluded part) / sigma, sigma^2 = the larger of the
sample variance and the variance the analytic value predicts (the sample variance is 0 when no
ray hits a small occluder) plus the integrator's own error, 1e-5 max(FF, 0.01) (test_polygon.py).
"""

import numpy as np
import warp as wp

from benchmarks.visibility_cases import (
    Config, box, evaluate, mc_occluded, predicted_variance, random_config, spread, uv_sphere,
)
from warp_ltc.visibility import FLAG_PIECES, FLAG_STRADDLE

wp.init()


def zscores(configs, r, m, rng):
    occ = r["unshadowed"][:, 0] - r["e"][:, 0]
    mean, _, _ = mc_occluded(configs, m, rng)
    # The variance (and which configurations are left out) come from a second, independent
    # run: estimated from the same samples as the mean, it is small exactly when the mean is
    # low, which skews z (the occluded part is Bernoulli-like) and biases any sum of z.
    _, var, w2 = mc_occluded(configs, m, rng)
    var = np.maximum(var, predicted_variance(occ, r["unshadowed"][:, 0], w2, m))
    var += (1e-5 * np.maximum(r["unshadowed"][:, 0], 1e-2)) ** 2
    # m samples cannot resolve less than one sample's weight: a tiny occluder hit by a single
    # ray is a Poisson count of 1, not a Gaussian 9-sigma event.
    var += w2 / (m * m)
    z = (occ - mean) / np.sqrt(var)
    # Lights grazing the horizon: if under 8 samples fall where the weight is nonzero, neither
    # variance estimate means anything; such configurations are left out (and counted).
    z[mc_occluded.support < 8] = np.nan
    return z, occ, mean


def rect_config(parts, x=(0, 0, 0), n=(0, 0, 1)):
    """A 1 x 1 rectangle at z = 2 above the point, emitting downwards."""
    return Config(np.array(x, float), np.array(n, float) / np.linalg.norm(n), np.array([0, 0, 2.0]), np.array([0.5, 0, 0]),
                  np.array([0, 0.5, 0]), parts)


def single(cf, m=65536, seed=0):
    r = evaluate([cf])
    z, occ, mean = zscores([cf], r, m, np.random.default_rng(seed))
    return r, z[0], occ[0], mean[0]


def test_01_random_configurations_match_monte_carlo():
    rng = np.random.default_rng(2021)
    configs = spread([random_config(rng) for _ in range(10000)])
    r = evaluate(configs)
    assert not np.isnan(r["e"]).any() and not np.isnan(r["unshadowed"]).any()
    flags = r["flags"]
    ok = flags == 0
    print(f"flags: {np.bincount(flags)} (bit 4 = straddles the light plane); overlapping occluders "
          f"{r['stats'][:, 2].sum()}, pieces {r['stats'][:, 3].sum()}")
    assert np.all((flags == 0) | (flags == FLAG_STRADDLE)), "only the straddling fallback is expected here"
    assert ok.sum() >= 8500
    z, occ, mean = zscores([c for c, k in zip(configs, ok) if k], {k: v[ok] for k, v in r.items()}, 128, rng)
    print(f"left out (MC support < 8 samples): {np.isnan(z).sum()}")
    assert np.isnan(z).sum() < 0.08 * len(z)  # mostly lights wholly below the horizon
    z = z[~np.isnan(z)]
    agg = z.sum() / np.sqrt(len(z))
    print(f"aggregate z {agg:.2f}, mean z^2 {np.mean(z * z):.3f}, max |z| {np.abs(z).max():.2f}, "
          f"occluded in {np.mean(occ > 0):.2f} of configurations")
    assert abs(agg) < 4.0
    assert np.mean(z * z) < 1.2
    assert np.abs(z).max() < 6.0
    assert np.mean(occ > 0) > 0.5  # the configurations do exercise occlusion


def test_02_few_configurations_many_rays():
    rng = np.random.default_rng(7)
    configs = spread([random_config(rng) for _ in range(48)])
    r = evaluate(configs)
    keep = r["flags"] == 0
    z, occ, mean = zscores([c for c, k in zip(configs, keep) if k], {k: v[keep] for k, v in r.items()}, 16384, rng)
    print(f"max |z| {np.abs(z).max():.2f}, max |error| {np.abs(occ - mean).max():.2e}")
    assert np.abs(z).max() < 4.5


def test_03_shared_edge():
    """Two boxes sharing a face, seen across the light: their silhouettes share an edge."""
    r, z, occ, mean = single(rect_config([box([-0.15, 0, 1], [0.15, 0.2, 0.1]), box([0.15, 0, 1], [0.15, 0.2, 0.1])]))
    assert r["flags"][0] == 0 and r["stats"][0, 2] == 2
    assert abs(z) < 4.0 and occ > 0


def test_04_occluder_touching_the_light():
    """A box whose top face lies in the light's plane, over part of the light."""
    r, z, occ, mean = single(rect_config([box([0.4, 0.4, 1.8], [0.3, 0.3, 0.2])]))
    assert r["flags"][0] == 0 and abs(z) < 4.0 and occ > 0


def test_05_occluder_behind_the_point_or_the_light():
    """Behind the point, and beyond the light: culled, the unshadowed value bit for bit."""
    r, z, occ, mean = single(rect_config([box([0, 0, -1], [0.5, 0.5, 0.2]), box([0, 0, 3], [2, 2, 0.2])]))
    assert r["flags"][0] == 0 and r["stats"][0, 2] == 0
    assert r["e"][0, 0] == r["unshadowed"][0, 0] and mean == 0.0


def test_06_nested_occluders():
    """A small box in front of a larger one, and one inside another: both orders."""
    for parts in ([box([0.1, 0, 1.2], [0.3, 0.3, 0.1]), box([0.1, 0, 0.8], [0.05, 0.05, 0.05])],
                  [box([0.1, 0, 0.8], [0.05, 0.05, 0.05]), box([0.1, 0, 1.2], [0.3, 0.3, 0.1])],
                  [box([0.2, 0.1, 1], [0.3, 0.2, 0.2]), box([0.2, 0.1, 1], [0.1, 0.1, 0.1])]):
        r, z, occ, mean = single(rect_config(parts))
        assert r["flags"][0] == 0 and abs(z) < 4.0 and occ > 0


def test_07_hole_inside_the_light():
    r, z, occ, mean = single(rect_config([box([0.05, -0.1, 1], [0.05, 0.08, 0.05])]))
    assert r["flags"][0] == 0 and r["stats"][0, 3] == 1 and abs(z) < 4.0


def test_08_full_umbra():
    """An occluder bigger than the light: exactly nothing visible."""
    r, z, occ, mean = single(rect_config([box([0, 0, 1], [1, 1, 0.1])]), m=4096)
    assert r["flags"][0] == 0 and r["e"][0, 0] == 0.0 and r["unshadowed"][0, 0] > 0.05


def test_09_sixty_four_occluders():
    """An 8 x 8 grid of small cubes between the point and the light, tilted."""
    rng = np.random.default_rng(3)
    parts = [box([-0.21 + 0.06 * i, -0.21 + 0.06 * j, 1.0 + 0.05 * rng.random()], [0.02, 0.02, 0.02])
             for i in range(8) for j in range(8)]
    r, z, occ, mean = single(rect_config(parts, n=(0.2, 0.1, 1)))
    print(f"stats {r['stats'][0]}, flags {r['flags'][0]}, z {z:.2f}")
    assert r["flags"][0] == 0 and r["stats"][0, 2] == 64 and abs(z) < 4.0


def test_09b_long_silhouettes_are_exact():
    """UV spheres whose silhouettes have more vertices than a polygon holds (24): the loop is
    walked edge by edge, alone and overlapping each other, analytic and within the MC noise."""
    for parts in ([uv_sphere([0.1, 0.05, 1.0], 0.2, 28, 14)],
                  [uv_sphere([0.1, 0.05, 1.0], 0.2, 28, 14), uv_sphere([-0.1, 0.0, 1.3], 0.15, 26, 13)]):
        r, z, occ, mean = single(rect_config(parts, n=(0.1, 0.0, 1)))
        print(f"stats {r['stats'][0]}, flags {r['flags'][0]}, z {z:.2f}")
        assert r["flags"][0] == 0 and r["stats"][0, 2] == len(parts) and abs(z) < 4.0 and occ > 0.01


def test_09c_piece_overflow_is_flagged():
    """A 64-vertex silhouette wholly inside the light makes a piece of more than PIECE_VERTS (32)
    vertices: flagged for the fallback, never integrated truncated."""
    r = evaluate([rect_config([uv_sphere([0.1, 0.05, 1.0], 0.2, 64, 32)])])
    assert r["flags"][0] & FLAG_PIECES


def test_10_straddling_occluder_is_flagged():
    """A box reaching through the light's plane cannot be one cone: flagged, not guessed."""
    r = evaluate([rect_config([box([0.2, 0, 2], [0.2, 0.2, 0.3])])])
    assert r["flags"][0] == FLAG_STRADDLE


def test_11_identity_ltc_is_the_form_factor():
    rng = np.random.default_rng(11)
    r = evaluate(spread([random_config(rng) for _ in range(200)]))
    np.testing.assert_array_equal(r["e"][:, 0], r["e"][:, 1])


def test_12_one_occluder_path_is_the_general_path_bit_for_bit():
    """visible_light.one_occluder_integrals (at most one overlapping occluder) against
    visibility.visible_integrals for every pair: same integrals, flags and counters, exactly."""
    rng = np.random.default_rng(12)
    configs = spread([random_config(rng, k_max=2) for _ in range(3000)])
    fast, general = evaluate(configs), evaluate(configs, union_only=True)
    overlap = fast["stats"][:, 2]
    print(f"overlapping occluders per pair: {np.bincount(overlap)}, umbra pairs: {(fast['e'][:, 0] == 0).sum()}")
    assert (overlap == 1).sum() > 500 and (overlap == 2).sum() > 100 and (fast["e"][:, 0] == 0).sum() > 20
    for k in ("e", "unshadowed", "stats", "flags"):
        assert np.array_equal(fast[k], general[k]), k
