"""warp_ltc.ltc_ratio against a float64 integral of the exact GGX lobe (fit.polygons.lobe_integral):
the corrected specular integral of random lights beats the plain LTC's at the median and p90,
converges to the exact point value for a vanishing light, leaves a light that holds the whole
lobe as the table has it, and is finite for degenerate and grazing inputs."""

import numpy as np
import pytest

from benchmarks.ltc_tables import ltc_ratio_energy  # the Warp kernel: quad loop, then ltc_ratio
from warp_ltc import tables
from warp_ltc.fit import groundtruth as gt
from warp_ltc.fit.polygons import lobe_integral, random_configs

from closed_forms import HEMISPHERE_QUAD

DEVICE = "cpu"


def run(wo, ax, ay, poly, aniso):
    """(magnitude x LTC integral, the same corrected, |F|, the correction) per light, F0 = 1."""
    tab = tables.load_aniso_table(DEVICE) if aniso else tables.load_iso_table(DEVICE)
    minv, mag, _ = tables.lookup_aniso(tab, wo, ax, ay) if aniso else tables.lookup_iso(tab, wo, ax)
    r = ltc_ratio_energy(minv, wo, ax, ay, mag, poly)
    return np.column_stack([mag * r[:, 0], mag * r[:, 1], r[:, 2], r[:, 3]])


@pytest.mark.parametrize("aniso, p50_max", [(False, 0.015), (True, 0.04)])
def test_01_random_lights_closer_to_the_exact_lobe(aniso, p50_max):
    """2000 lights of the benchmark's distribution (aniso: 678 kept; with 600, 218 kept, p90
    rested on ~20 lights, and for the v1.5 table it read 51.5 -> 54.5 %). Measured, v1.5
    table: aniso p50 5.6 -> 2.3 %, p90 53.9 -> 39.0 %; iso p50 4.0 -> 0.7 %, p90 27.2 -> 7.6 %."""
    wo, ax, ay, poly = random_configs(2000, np.random.default_rng(21), aniso)
    ref = lobe_integral(wo, ax, ay, poly, n_log2=10, seed=5)
    mag = np.concatenate([gt.magnitude(wo[s:s + 200], ax[s:s + 200], ay[s:s + 200], 1 << 13, s)[0]
                          for s in range(0, len(wo), 200)])
    keep = ref >= 1e-3 * mag  # as benchmarks/ltc_tables.py
    r = run(wo, ax, ay, poly, aniso)
    assert np.isfinite(r).all() and keep.sum() > 150
    err_ltc = np.abs(r[keep, 0] - ref[keep]) / ref[keep]
    err_cor = np.abs(r[keep, 1] - ref[keep]) / ref[keep]
    q = lambda e, p: float(np.percentile(e, p))  # noqa: E731
    print(f"aniso={aniso}: p50 {q(err_ltc, 50):.4f} -> {q(err_cor, 50):.4f}, p90 {q(err_ltc, 90):.3f} -> {q(err_cor, 90):.3f}")
    assert q(err_cor, 50) < min(p50_max, 0.6 * q(err_ltc, 50))
    assert q(err_cor, 90) < q(err_ltc, 90)


def test_02_vanishing_light_gets_the_exact_point_value():
    """A light 6e-4 across: the corrected integral is the lobe's value there times the light's
    solid angle, where the plain LTC is off by its table's pointwise error. (Where the LTC has
    no mass at all, below its cosine-space horizon, a factor cannot help: those are left out.)"""
    rng = np.random.default_rng(3)
    n = 400
    wo, ax, ay, _ = random_configs(n, rng, True)
    wi = gt.ltc_sample(np.tile(np.eye(3), (n, 1, 1)), rng.random((n, 1)), rng.random((n, 1)))[:, 0]
    t1 = np.cross(wi, [0.3, 0.5, 0.8]); t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(wi, t1)
    h = 3e-4
    poly = np.stack([wi - h * t1 - h * t2, wi + h * t1 - h * t2, wi + h * t1 + h * t2, wi - h * t1 + h * t2], 1)
    exact = gt.lobe(wo, wi, ax, ay) * (2 * h) ** 2  # unit distance, facing the point
    r = run(wo, ax, ay, poly, True)
    ok = (exact > 1e-3 * (2 * h) ** 2) & (r[:, 0] > 0)
    err_ltc = np.abs(r[ok, 0] - exact[ok]) / exact[ok]
    err_cor = np.abs(r[ok, 1] - exact[ok]) / exact[ok]
    print(f"vanishing light: median error {np.median(err_ltc):.4f} -> {np.median(err_cor):.5f}")
    assert ok.sum() > 100 and np.median(err_ltc) > 0.02
    # What is left: float32 rounding of so small a loop, and the sharpest lobes (alpha ~ 0.003)
    # varying across even this light.
    assert np.median(err_cor) < 2e-3 and np.percentile(err_cor, 90) < min(0.03, 0.2 * np.percentile(err_ltc, 90))


def test_03_whole_lobe_keeps_the_table_and_degenerate_inputs_stay_finite():
    """A light over the whole upper hemisphere: factor 1 (the tables hold that integral). Grazing
    views, the smallest alphas, empty and edge-on lights: finite factors."""
    rng = np.random.default_rng(4)
    n = 300
    wo, ax, ay, _ = random_configs(n, rng, True)
    r = run(wo, ax, ay, np.tile(HEMISPHERE_QUAD, (n, 1, 1)), True)
    print(f"whole lobe: |F| >= {r[:, 2].min():.4f}, factor in [{r[:, 3].min():.5f}, {r[:, 3].max():.5f}]")
    # Not quite 1: an LTC puts some mass where M maps it below the horizon, which no light covers.
    assert np.all(r[:, 2] > 0.8) and np.allclose(r[:, 3], 1.0, atol=5e-3)
    wo[:100] = np.array([1.0, 0.0, 1e-7]) / np.sqrt(1 + 1e-14)  # grazing
    ax[100:200], ay[100:200] = 1e-6, 1e-6  # below the tables' ALPHA_MIN
    poly = rng.normal(size=(n, 4, 3))
    poly[200:250] = 0.0  # empty
    poly[250:, :, 2] = 0.0  # edge-on, on the horizon
    assert np.isfinite(run(wo, ax, ay, poly, True)).all()
