"""LTC tables: reproducibility, continuity across folds, normalisation, robustness.

One property per test. Float64 references come from warp_ltc.fit.groundtruth.
"""

import numpy as np
import pytest
import warp as wp

from warp_ltc import tables
from warp_ltc.fit import grid
from warp_ltc.fit import groundtruth as gt

from closed_forms import HEMISPHERE_QUAD

wp.config.log_level = wp.LOG_WARNING


@pytest.fixture(scope="module")
def iso():
    return tables.load_iso_table("cpu")


@pytest.fixture(scope="module")
def aniso():
    return tables.load_aniso_table("cpu")


def ltc_l1(m1: np.ndarray, m2: np.ndarray, n: int = 8192, seed: int = 0) -> np.ndarray:
    """int |q1 - q2| of two LTCs by MIS of both (float64); per row."""
    u = np.random.default_rng(seed).random((4, len(m1), n // 2))
    w = np.concatenate([gt.ltc_sample(m1, u[0], u[1]), gt.ltc_sample(m2, u[2], u[3])], 1)
    q1, q2 = gt.ltc_density(m1, w), gt.ltc_density(m2, w)
    return (np.abs(q1 - q2) / (0.5 * (q1 + q2))).mean(-1)


def test_01_iso_refit_matches_shipped(iso):
    # Three cells refitted from scratch with about half the shipped samples (576 vs 1024, so
    # different sample points). The refit must be closer to the shipped LTC than half the
    # shipped LTC's own L1 distance to GGX: a difference users cannot tell from the fit error.
    from warp_ltc.fit.isotropic import fit_cells

    t, r = np.array([20, 40, 55]), np.array([30, 45, 12])
    wo, alpha = grid.iso_grid()
    minv, _ = fit_cells(wo[t, r], alpha[t, r], side=24, progress=False)
    shipped = tables.read_table("iso")["minv"][t, r].astype(np.float64)
    m = np.zeros((3, 3, 3))
    m[:, [0, 0, 2, 2], [0, 2, 0, 2]] = shipped
    m[:, 1, 1] = 1.0
    fit_error = gt.lobe_l1(m, wo[t, r], alpha[t, r], alpha[t, r])
    assert (ltc_l1(minv, m) < 0.5 * fit_error).all()


def test_02_iso_continuous_at_normal_incidence(iso):
    # phi is undefined at normal incidence; R(phi) Minv R(-phi) must not jump there. At 1e-5
    # rad from the normal the lookup moves 63 * 1e-5 / sqrt(2) of a row: changes < 1e-3.
    eps = 1e-5
    phi = np.linspace(0, 2 * np.pi, 16)
    wo = np.stack([eps * np.cos(phi), eps * np.sin(phi), np.ones_like(phi)], -1)
    for alpha in (1e-4, 0.05, 0.5, 1.0):
        m, _, _ = tables.lookup_iso(iso, wo, alpha)
        m0, _, _ = tables.lookup_iso(iso, np.array([[0.0, 0.0, 1.0]]), alpha)
        assert np.abs(m - m0).max() < 1e-3 * np.abs(m0).max()


def test_03_lobe_normalised(iso):
    # The looked-up LTC integrates to 1 over the sphere (Fibonacci-lattice quadrature).
    n = 400_000
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    r = np.sqrt(1 - z * z)
    a = np.pi * (1 + 5 ** 0.5) * k
    w = np.stack([r * np.cos(a), r * np.sin(a), z], -1)
    wo = grid.view_dir(np.array([1.0, 0.8, 0.4]), 0.3)
    m, _, _ = tables.lookup_iso(iso, wo, np.array([0.2, 0.5, 0.9]))
    total = gt.ltc_density(m.astype(np.float64), np.broadcast_to(w, (3, n, 3))).mean(-1) * 4 * np.pi
    np.testing.assert_allclose(total, 1.0, atol=2e-3)


def test_04_iso_magnitude_fresnel_match_float64(iso):
    # Table values at random points (bilinear) vs a float64 MC estimate (2^17 samples).
    rng = np.random.default_rng(4)
    t, rough = rng.random(24), rng.uniform(0.05, 1.0, 24)
    wo, alpha = grid.view_dir(grid.cos_from_t(t), rng.random(24) * 6), rough ** 2
    _, mag, fres = tables.lookup_iso(iso, wo, alpha)
    mag64, fres64 = gt.magnitude(wo, alpha, alpha, n=1 << 17)
    np.testing.assert_allclose(mag, mag64, rtol=0.01)  # bilinear error is below 1%
    np.testing.assert_allclose(fres, fres64, atol=2e-3)


def _check_regular(m: np.ndarray):
    assert np.isfinite(m).all()
    det = np.linalg.det(m.astype(np.float64))
    assert (det > 0).all(), "det must stay positive (winding)"
    assert np.linalg.cond(m.astype(np.float64)).max() < 1e9


def _wild_inputs(n: int = 3000):
    rng = np.random.default_rng(6)
    wo = rng.normal(size=(n, 3)) * rng.choice([1e-30, 1e-3, 1.0, 1e20], (n, 1))
    wo[:10] = [[0, 0, 0], [np.nan, 0, 1], [0, 0, -1], [1, 0, 0], [0, 1, 0], [np.inf, 0, 1],
               [0, 0, 1], [-1, -1, 0], [1e-40, 0, 1], [0, -1e-40, 1]]
    alpha = rng.choice([-1.0, 0.0, 1e-8, 1e-4, 0.3, 1.0, 5.0, np.nan, np.inf], (2, n))
    alpha[:, 2 * n // 3:] = rng.random((2, n - 2 * n // 3))
    return wo, alpha


def test_05_iso_never_singular(iso):
    wo, alpha = _wild_inputs()
    m, mag, fres = tables.lookup_iso(iso, wo, alpha[0])
    _check_regular(m)
    assert np.isfinite(mag).all() and np.isfinite(fres).all()


def test_06_aniso_never_singular(aniso):
    wo, alpha = _wild_inputs()
    m, mag, fres = tables.lookup_aniso(aniso, wo, alpha[0], alpha[1])
    _check_regular(m)
    assert np.isfinite(mag).all() and np.isfinite(fres).all()


@pytest.mark.parametrize("fold", ["x_mirror", "y_mirror", "swap", "normal"])
def test_07_aniso_continuous_across_folds(aniso, fold):
    # Pairs of inputs 2e-5 apart on either side of each fold give (nearly) the same matrix.
    rng = np.random.default_rng(7)
    n, eps = 200, 1e-5
    ax = np.maximum(rng.random(n), 0.01) ** 2
    ay = ax * rng.uniform(0.05, 1.0, n)
    th, ph = rng.uniform(0.05, 1.5, n), rng.uniform(0, 2 * np.pi, n)
    wo = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    a, b = [wo.copy(), wo.copy()], [ax, ax]
    c = [ay, ay]
    if fold == "x_mirror":
        a[0][:, 0], a[1][:, 0] = -eps, eps
    elif fold == "y_mirror":
        a[0][:, 1], a[1][:, 1] = -eps, eps
    elif fold == "swap":
        b = [ax, ax * (1 + 2 * eps)]
        c = [ax * (1 + 2 * eps), ax]
    else:
        a = [np.stack([eps * np.cos(ph), eps * np.sin(ph), np.ones(n)], -1),
             np.stack([eps * np.cos(ph + 2), eps * np.sin(ph + 2), np.ones(n)], -1)]
    # Compared as forward M, the matrix the table blends: the lookup's largest slope is ~1 per
    # unit of table coordinate over ~1/7-wide cells; allow 1e-3 of the matrix norm, 20x above the
    # worst slope times 2e-5, far below a real jump. (Its inverse, the Minv returned, has
    # condition numbers ~7000 at alpha = 1e-4, which multiply any slope: 1.5e-3 there for v1.5.)
    m0 = np.linalg.inv(tables.lookup_aniso(aniso, a[0], b[0], c[0])[0].astype(np.float64))
    m1 = np.linalg.inv(tables.lookup_aniso(aniso, a[1], b[1], c[1])[0].astype(np.float64))
    assert np.abs(m0 - m1).max() < 1e-3 * np.abs(m0).max()


def test_08_aniso_isotropic_limit_matches_iso(aniso, iso):
    # With alpha_x = alpha_y the 4D table must describe the iso table's lobe. Compared at the
    # aniso nodes (where neither table interpolates in alpha, theta) for L1 < 0.1: both fits
    # are within ~0.05 of GGX there, with different objectives.
    u = np.arange(1, 8) / 7
    rx, t, ph = [a.ravel() for a in np.meshgrid(u, u[:-1], [0.0, 0.4, 1.3], indexing="ij")]
    alpha = grid.aniso_alphas(rx, 1.0, aniso.alpha_power)[0]  # the nodes of the table's alpha axis
    wo = grid.view_dir(1 - t ** 2, ph)
    ma = tables.lookup_aniso(aniso, wo, alpha, alpha)[0].astype(np.float64)
    mi = tables.lookup_iso(iso, wo, alpha)[0].astype(np.float64)
    assert np.median(ltc_l1(ma, mi)) < 0.05 and ltc_l1(ma, mi).max() < 0.1


def test_09_aniso_magnitude_matches_float64(aniso):
    wo, ax, ay = grid.aniso_grid()
    idx = tuple(np.random.default_rng(9).integers(0, 8, (4, 24)))
    _, mag, fres = tables.lookup_aniso(aniso, wo[idx], ax[idx], ay[idx])
    mag64, fres64 = gt.magnitude(wo[idx], ax[idx], ay[idx], n=1 << 17)
    np.testing.assert_allclose(mag, mag64, rtol=5e-3, atol=1e-4)
    np.testing.assert_allclose(fres, fres64, atol=2e-3)


def test_10_aniso_refit_matches_shipped(aniso):
    # As test_01 for three interior 4D cells of stage 1 (the per-node fits that stage 2 starts
    # from, shipped as stage1_minv; since v1.5 W1 on fresh samples, 1024 samples, 64 directions,
    # 6000 steps on an H100): refitted on the CPU with 256 samples, 16 directions, 600 steps and
    # another seed, closer to the shipped LTC than half its L1 to GGX.
    from warp_ltc.fit.anisotropic import stage1_cells

    meta = tables.read_table("aniso")["meta"]
    assert tuple(map(int, meta["code_version"].split("."))) >= (1, 5) and float(meta["alpha_power"]) == grid.ANISO_POWER
    idx = tuple(np.array([[4, 4, 3, 3], [6, 5, 2, 5], [3, 6, 4, 2]]).T)
    wo, ax, ay = (a[idx] for a in grid.aniso_grid())
    m, _, _ = stage1_cells(wo, ax, ay, samples=256, iters=600, polish_iters=0, fresh=True, n_dirs=16,
                           sw_power=1, seed=5, progress=False)
    shipped = tables.read_table("aniso")["stage1_minv"][idx].astype(np.float64)
    fit_error = gt.lobe_l1(shipped, wo, ax, ay)
    assert (ltc_l1(m, shipped) < 0.5 * fit_error).all()


def table_points(u: np.ndarray):
    """(wo, alpha_x, alpha_y) at aniso table coordinates u (N, 4) in [0, 1]."""
    ax, ay = grid.aniso_alphas(u[:, 0], u[:, 1])
    return grid.view_dir(grid.cos_from_t(u[:, 2]), u[:, 3] * np.pi / 2), ax, ay


def test_11_aniso_stage2_refit_reproduces_shipped(aniso):
    # Stage 2 (the joint refit through the quadrilinear lookup) rerun from the shipped stage-1
    # nodes on one interior 4D cell: its 16 nodes and 640 random points inside it, with the
    # shipped blend and lights drawn afresh for these points. Since v1.5 the shipped stage 2 is a
    # short step from stage 1 (100 steps at lr 2e-3: median lobe L1 0.023 from stage 1 in this
    # cell, against 0.085 to GGX), and a one-cell refit does not take the same step (the shipped
    # nodes also answer to the 15 neighbouring cells), so v1.4's check, nearer the shipped table
    # than stage 1, no longer applies. Checked instead: the refit lowers its irradiance objective
    # by >= 1 %, lands as near the shipped LTC as stage 1 is (within 1.25x) and at a fraction of
    # the table's own error against GGX, and does not make that error worse.
    import torch

    from warp_ltc.fit.refine import canonical_forward, interpolate, refine_table, table_coords, view_to_local

    f = tables.read_table("aniso")
    blend = f["meta"].get("blend", "view")
    s1 = canonical_forward(f["stage1_minv"].astype(np.float64))
    lo = np.array([3, 3, 2, 2]) / 7.0
    corners = np.array(np.meshgrid(*[[0, 1]] * 4, indexing="ij")).reshape(4, -1).T / 7.0 + lo
    inside = lo + np.random.default_rng(5).random((640, 4)) / 7.0

    u = np.concatenate([corners, inside])
    refit, before, after = refine_table(s1, progress=False, points=table_points(u), blend=blend)

    def minv_at(stored, wo, ax, ay):  # tables as stored (symmetrised) for `blend`
        u = torch.from_numpy(table_coords(wo, ax, ay)).float()
        phi = torch.from_numpy(np.arctan2(wo[:, 1], wo[:, 0])).float()
        return torch.linalg.inv(interpolate(torch.from_numpy(stored).float(), u, phi, blend)).double().numpy()

    s1_stored = view_to_local(torch.from_numpy(s1)).numpy() if blend == "local" else s1
    q = table_points(inside)
    m_refit, m_shipped, m_stage1 = (minv_at(t, *q) for t in (refit, f["m"].astype(np.float64), s1_stored))
    d_refit, d_stage1 = ltc_l1(m_refit, m_shipped), ltc_l1(m_stage1, m_shipped)
    e_shipped, e_refit = gt.lobe_l1(m_shipped, *q), gt.lobe_l1(m_refit, *q)
    print(f"irradiance objective {before['irradiance']:.4f} -> {after['irradiance']:.4f}; L1 to shipped: refit "
          f"median {np.median(d_refit):.4f} max {d_refit.max():.4f}, stage 1 median {np.median(d_stage1):.4f}; "
          f"L1 to GGX: shipped {np.median(e_shipped):.4f}, refit {np.median(e_refit):.4f}")
    assert after["irradiance"] < 0.99 * before["irradiance"]
    assert np.median(d_refit) < 1.25 * np.median(d_stage1)
    assert np.median(d_refit) < 0.35 * np.median(e_shipped) and d_refit.max() < 1.5 * np.median(e_shipped)
    assert np.median(e_refit) < 1.05 * np.median(e_shipped)


def test_12_torch_ltc_polygon_matches_float64():
    # The differentiable LTC polygon integral of stage 2 (fit/polygon_torch.py, fixed-shape
    # Sutherland-Hodgman with repeated-vertex padding) against the benchmark's per-polygon
    # numpy clip + edge sum, in float64, on the fit's random triangles and quads under random
    # matrices: about a third cross the LTC's horizon, a sixth lie wholly below it.
    import torch

    from benchmarks.ltc_tables import ltc_energy
    from warp_ltc.fit.polygon_torch import ltc_polygon
    from warp_ltc.fit.polygons import random_polygons

    rng = np.random.default_rng(12)
    poly = random_polygons(1000, rng)
    minv = np.eye(3) + 0.5 * rng.normal(size=(1000, 3, 3))
    minv[np.linalg.det(minv) < 0, 0] *= -1
    z = np.einsum("bij,bmj->bmi", minv, poly)[..., 2]
    crossing, below = (z.min(1) < 0) & (z.max(1) > 0), z.max(1) < 0
    assert crossing.sum() > 200 and below.sum() > 50
    m = torch.from_numpy(minv).requires_grad_(True)
    e = ltc_polygon(m, torch.from_numpy(poly))
    e.sum().backward()
    np.testing.assert_allclose(e.detach().numpy(), ltc_energy(minv, poly), rtol=1e-12, atol=1e-14)
    assert np.isfinite(m.grad.numpy()).all()  # also through padding and empty polygons


def test_13_vectorised_polygon_integral_matches_benchmark():
    # fit/polygons.lobe_integral (the stage-2 training targets) against the benchmark's
    # per-polygon MIS reference, independent samples: they agree within the estimators' noise.
    from benchmarks.ltc_tables import reference
    from warp_ltc.fit.polygons import lobe_integral, random_configs

    wo, ax, ay, poly = random_configs(200, np.random.default_rng(13), True)
    ref = reference(wo, ax, ay, poly, seed=0)
    ours = lobe_integral(wo, ax, ay, poly, n_log2=11, seed=5)
    keep = ref > 1e-3 * gt.magnitude(wo, ax, ay, n=4096)[0]
    np.testing.assert_array_equal(ours == 0, ref == 0)
    rel = np.abs(ours - ref)[keep] / ref[keep]
    assert np.median(rel) < 0.01 and np.percentile(rel, 90) < 0.05


@pytest.mark.parametrize("axis", ["alpha_power", "lambda_power"])
def test_13_linear_axes_map_nodes_onto_themselves(axis):
    """A table on an alpha-uniform axis (alpha_power 1) or a ratio-uniform one (lambda_power 1,
    alpha_y / alpha_x = j / 7; both KT 2022's) returns its node values at its nodes; read on
    v1.4's axes (0.5: roughness, sqrt of the ratio) the same alphas fall between nodes; powers
    outside (0, 1] raise."""
    n = grid.ANISO_N
    shape = [1, 1, 1, 1]
    shape[0 if axis == "alpha_power" else 1] = n
    m = np.zeros((n,) * 4 + (3, 3))
    m[..., 0, 0] = m[..., 1, 1] = 1.0 + np.arange(n).reshape(shape)  # isotropic about z: the view-frame turn leaves it alone
    m[..., 2, 2] = 1.0
    ones = np.ones((n,) * 4)
    nodes = np.arange(1, n) / (n - 1)
    if axis == "alpha_power":
        ax = ay = grid.aniso_alphas(nodes, 1.0, power=1.0)[0]
    else:
        ax, ay = grid.aniso_alphas(np.full(n - 1, 0.7), nodes, power=0.5, lambda_power=1.0)
    wo = np.tile([[0.3, 0.2, np.sqrt(1 - 0.13)]], (n - 1, 1))
    expect = 1.0 / (2.0 + np.arange(n - 1))
    for power, exact in ((1.0, True), (0.5, False)):
        minv = tables.lookup_aniso(tables.aniso_table(m, ones, ones, "cpu", **{axis: power}), wo, ax, ay)[0]
        got = minv[:, 0, 0] / minv[:, 2, 2]
        assert np.allclose(got, expect, rtol=1e-5) == exact, (power, got)
    for bad in (0.0, 1.5):
        with pytest.raises(ValueError, match=axis):
            tables.aniso_table(m, ones, ones, "cpu", **{axis: bad})


def test_14_fresh_sample_fit_generalises_better_than_a_fixed_set():
    """fit_cells(fresh=True) draws new lobe samples every step, so it cannot overfit one sample
    set: on samples neither fit saw, its SW distance beats the fixed-set fit's at a small sample
    count (three interior cells at high roughness, where the fixed set overfits most)."""
    from warp_ltc.fit.anisotropic import fit_cells, sw_distance

    idx = tuple(np.array([[6, 4, 3, 2], [6, 6, 5, 5], [5, 3, 2, 7]]).T)
    wo, ax, ay = (a[idx] for a in grid.aniso_grid())
    held_out = {}
    for fresh in (False, True):
        m, _ = fit_cells(wo, ax, ay, samples=64, iters=150, seed=3, progress=False, fresh=fresh)
        held_out[fresh] = sw_distance(m, wo, ax, ay, samples=4096, seed=99)
    assert np.all(np.isfinite(held_out[True]))
    assert np.median(held_out[True] / held_out[False]) < 0.8, held_out


def test_14b_w1_fit_matches_the_lobe_as_the_w2_fit_does():
    """fit_cells(sw_power=1), KT 2022's L1 of sorted projections: on held-out samples its W2
    distance is within 1.5x of the W2 fit's at every cell and 3x below one barely fitted step's
    (the moment guess), so the loss really trains the matrices; other powers are refused."""
    from warp_ltc.fit.anisotropic import fit_cells, sw_distance

    idx = tuple(np.array([[6, 4, 3, 2], [6, 6, 5, 5], [5, 3, 2, 7], [3, 1, 5, 3]]).T)
    wo, ax, ay = (a[idx] for a in grid.aniso_grid())
    held_out = {}
    for power, iters in ((2, 150), (1, 150), (1, 1)):
        m, _ = fit_cells(wo, ax, ay, samples=64, iters=iters, seed=3, progress=False, fresh=True, sw_power=power)
        held_out[power, iters] = sw_distance(m, wo, ax, ay, samples=4096, seed=99)
    assert np.all(held_out[1, 150] < 1.5 * held_out[2, 150]), held_out
    assert np.all(held_out[1, 150] < 0.35 * held_out[1, 1]), held_out
    with pytest.raises(ValueError, match="sw_power"):
        fit_cells(wo, ax, ay, samples=16, iters=1, progress=False, sw_power=3)


def test_15_stage1_only_writes_what_stage1_reads(tmp_path):
    """`--stage1-only` (stage 1 on one machine, stage 2 on another) refuses a run that would
    overwrite the shipped table or has nothing to split, and writes the keys `--stage1` loads:
    on a 2^4 grid, the per-node fits with the symmetries imposed and regular, det > 0."""
    from warp_ltc.fit.__main__ import main
    from warp_ltc.fit.anisotropic import fit_table

    for argv in (["aniso", "--stage1-only"], ["iso", "--stage1-only", "--out", str(tmp_path / "x.npz")],
                 ["aniso", "--stage1-only", "--out", str(tmp_path / "x.npz"), "--stage1", str(tmp_path / "y.npz")]):
        with pytest.raises(SystemExit):
            main(argv)
    tab = fit_table(samples=16, iters=2, n=2, progress=False, stage1_only=True, from_iso=False)
    assert set(tab) == {"stage1_minv", "objective", "settings"}
    minv = tab["stage1_minv"].astype(np.float64)
    assert minv.shape == (2,) * 4 + (3, 3) and np.all(np.linalg.det(minv) > 0)
    np.testing.assert_allclose(minv[:, 0, 0, 1], minv[:, 0, 0, 0], atol=1e-6)  # theta_v = 0: no phi
    s = tab["settings"]
    assert s["objective"] == "sliced-W1" and s["fresh_samples"] and s["isotropic_slice"] == "fitted"
    tab = fit_table(samples=16, iters=2, n=2, polish_iters=0, progress=False, stage1_only=True, sw_power=2)
    assert tab["settings"]["objective"] == "sliced-W2"
    assert tab["settings"]["isotropic_slice"].startswith("iso table") and np.all(np.linalg.det(tab["stage1_minv"]) > 0)


@pytest.mark.parametrize("blend", ["view", "local"])
def test_16_fit_blend_is_the_renderer_lookup(aniso, blend):
    """Stage 2 optimises what the renderer looks up: the fit's torch blend (refine.interpolate)
    of a table stored for either blend equals warp_ltc.tables' lookup at random canonical-quadrant
    inputs (float32 lookup against float64 torch; alpha_y >= 0.008, as below that M is nearly
    singular and float32 inversion, or the lookup's degenerate-cell fallback, dominates)."""
    import torch

    from warp_ltc.fit.refine import canonical_forward, interpolate, table_coords, view_to_local

    f = tables.read_table("aniso")
    power = dict(alpha_power=float(f["meta"].get("alpha_power", 0.5)), lambda_power=float(f["meta"].get("lambda_power", 0.5)))
    view = canonical_forward(f["stage1_minv"].astype(np.float64))
    stored = view_to_local(torch.from_numpy(view)).numpy() if blend == "local" else view
    ones = np.ones((grid.ANISO_N,) * 4)
    tab = tables.aniso_table(stored, ones, ones, "cpu", blend=blend, **power)
    rng = np.random.default_rng(16)
    n = 500
    ax = rng.uniform(0.04, 1.0, n)
    ay = ax * rng.uniform(0.2, 1.0, n)
    wo = grid.view_dir(rng.uniform(0.05, 1.0, n), rng.uniform(0.0, np.pi / 2, n))
    u = torch.from_numpy(table_coords(wo, ax, ay, **power))
    phi = torch.from_numpy(np.arctan2(wo[:, 1], wo[:, 0]))
    m = interpolate(torch.from_numpy(stored), u, phi, blend).numpy()
    minv = np.linalg.inv(m)
    got = tables.lookup_aniso(tab, wo, ax, ay)[0].astype(np.float64)
    scale = np.abs(minv).max(axis=(1, 2))
    err = np.abs(got - minv).max(axis=(1, 2)) / scale
    assert np.median(err) < 1e-5 and np.percentile(err, 99) < 1e-3, (np.median(err), err.max())
    with pytest.raises(ValueError, match="blend"):
        tables.aniso_table(stored, ones, ones, "cpu", blend="sideways")


def test_17_training_targets_parallel_and_narrow_lobe_samples():
    """Stage 2's training targets: lobe_integral spread over threads returns the serial
    result bit for bit, and polygon_targets integrates the lights of narrow lobes with the
    extra samples LOW_ALPHA_EXTRA_LOG2 names (a point below 0.01 with 2^4 x the samples)."""
    from warp_ltc.fit.polygons import lobe_integral, polygon_targets, random_configs

    wo, ax, ay, poly = random_configs(400, np.random.default_rng(17), True)
    serial = lobe_integral(wo, ax, ay, poly, n_log2=6, seed=2, chunk=32)
    np.testing.assert_array_equal(lobe_integral(wo, ax, ay, poly, n_log2=6, seed=2, chunk=32, workers=2), serial)
    wo = grid.view_dir(np.array([0.7, 0.6]), np.array([0.3, 1.0]))
    ax, ay = np.array([0.008, 0.5]), np.array([0.006, 0.3])
    idx, p, share = polygon_targets(wo, ax, ay, 8, seed=5, n_log2=4, min_share=0.0, workers=1)
    from warp_ltc.fit.targets import magnitude_fresnel

    mag = magnitude_fresnel(wo, ax, ay, 64, 6, "cpu")[0]
    for i, extra in ((0, 4), (1, 0)):
        sel = idx == i
        e = lobe_integral(wo[idx][sel], ax[idx][sel], ay[idx][sel], p[sel], 4 + extra, 5, chunk=max(16, 256 >> extra))
        np.testing.assert_allclose(share[sel], e / mag[i], rtol=1e-12)


def test_18_stage2_targets_cache(tmp_path):
    """--targets-cache: stage 2 writes its training lights once and reads them back (the same
    objective), and refuses a cache drawn for other points."""
    from warp_ltc.fit.refine import canonical_forward, refine_table

    f = tables.read_table("aniso")
    s1 = canonical_forward(f["stage1_minv"].astype(np.float64))
    u = np.random.default_rng(18).random((12, 4))

    cache = tmp_path / "lights.npz"
    runs = [refine_table(s1, iters=1, progress=False, points=table_points(u), targets_cache=cache)[1] for _ in range(2)]
    assert cache.exists() and runs[0] == runs[1] and runs[0]["irradiance"] > 0
    with pytest.raises(ValueError, match="other points"):
        refine_table(s1, iters=1, progress=False, points=table_points(u[::-1]), targets_cache=cache)


def test_19_training_lights_beside_stage1(tmp_path):
    """The child process that draws stage 2's lights during a GPU stage 1 writes exactly what the
    fit would compute in-process, and a failing child raises with its log."""
    from warp_ltc.fit.training_lights import (finish_training_lights, refinement_points, start_training_lights,
                                              training_lights)

    cache = tmp_path / "lights.npz"
    assert finish_training_lights(start_training_lights(cache, 4, 21, 2, "cpu"), cache) > 0
    with np.load(cache) as f:
        child = f["idx"], f["poly"], f["share"]
    here = training_lights(*refinement_points(4, 21, 2), 21, "cpu", workers=1)
    assert len(here[0]) > 0
    for a, b in zip(child, here):
        np.testing.assert_array_equal(a, b)
    blocked = tmp_path / "blocked.npz"
    blocked.mkdir()  # the child cannot write its cache here
    with pytest.raises(RuntimeError, match="training lights"):
        finish_training_lights(start_training_lights(blocked, 4, 21, 2, "cpu"), blocked)


def test_20_aniso_alpha_min_row_is_the_isotropic_lobe(aniso):
    """At alpha_x = ALPHA_MIN, alpha_y = max(alpha_x lambda, ALPHA_MIN) = alpha_x for every lambda:
    the row's nodes are its lambda = 1 node (v1.7), and every node's LTC keeps >= 0.9 of its mass
    above the horizon (v1.6's separately fitted row put up to half of it below, at grazing views)."""
    from benchmarks.ltc_tables import ltc_ratio_energy

    f = tables.read_table("aniso")
    assert f["meta"]["blend"] == "local"  # m holds each node's local-frame M
    m = f["m"].astype(np.float64)
    np.testing.assert_allclose(m[0], np.broadcast_to(m[0, -1:], m[0].shape), atol=1e-6)
    wo, ax, ay = (a.reshape(-1, *a.shape[4:]) for a in grid.aniso_grid())
    minv = np.linalg.inv(m).reshape(-1, 3, 3)
    above = ltc_ratio_energy(minv.astype(np.float32), wo, ax, ay, np.ones(len(wo)), np.tile(HEMISPHERE_QUAD, (len(wo), 1, 1)))[:, 2]
    print(f"node LTC mass above the horizon: min {above.min():.4f}")
    assert above.min() >= 0.9
