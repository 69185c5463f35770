"""Hair BSDF tests in the style of Mitsuba 3's test_hair.py and pbrt-v4's hair tests: numbered,
one property each, on beta_m, beta_n in {0.1, 0.3, 0.5, 0.7, 0.9} with sigma_a = 0 unless said.

Uniform estimates stratify (h, z = sin theta_i, phi_i) on a jittered grid: each sample is still
uniform, but the estimate of a lobe 1/500 of the sphere wide reaches 1 % in ~1e6 samples on a
one-thread CPU instead of ~1e8 (Mitsuba's count) for independent samples.
"""

import itertools

import numpy as np
import pytest
import scipy.stats
import warp as wp

from warp_hair.bsdf import (HairMaterial, hair_bsdf_eval, hair_bsdf_eval_pdf, hair_bsdf_pdf, hair_bsdf_sample,
                            hair_bsdf_setup, hair_frame, hair_material, sigma_a_from_concentration,
                            sigma_a_from_reflectance)
from warp_hair.lobes import mp, mp_log_norm

DEVICE = "cpu"
BETAS = [0.1, 0.3, 0.5, 0.7, 0.9]
COMBOS = list(itertools.product(BETAS, BETAS))


@wp.func
def stratified_sphere(i: int, nz: int, nphi: int, uz: float, up: float) -> wp.vec3:
    z = -1.0 + 2.0 * (float(i % nz) + uz) / float(nz)
    phi = 2.0 * wp.pi * (float((i / nz) % nphi) + up) / float(nphi)
    r = wp.sqrt(wp.max(1.0 - z * z, 0.0))
    return wp.vec3(z, r * wp.cos(phi), r * wp.sin(phi))


@wp.kernel
def uniform_kernel(m: HairMaterial, wo: wp.vec3, nz: int, nphi: int, nh: int, seed: int, out: wp.array[wp.vec3]):
    i = wp.tid()
    st = wp.rand_init(seed, i)
    h = -1.0 + 2.0 * (float(i / (nz * nphi)) + wp.randf(st)) / float(nh)
    wi = stratified_sphere(i, nz, nphi, wp.randf(st), wp.randf(st))
    out[i] = hair_bsdf_eval(hair_bsdf_setup(m, h), wo, wi) * (4.0 * wp.pi)


@wp.kernel
def sample_kernel(m: HairMaterial, wo: wp.vec3, seed: int, weight: wp.array[wp.vec3], check: wp.array[wp.vec3]):
    i = wp.tid()
    st = wp.rand_init(seed, i)
    h = -1.0 + 2.0 * wp.randf(st)
    b = hair_bsdf_setup(m, h)
    s = hair_bsdf_sample(b, wo, wp.randf(st), wp.vec2(wp.randf(st), wp.randf(st)))
    weight[i] = s.f / s.pdf
    # The separate verbs at the sampled wi: eval * cos / pdf, and the pdfs' relative disagreement.
    pdf = hair_bsdf_pdf(b, wo, s.wi)
    check[i] = wp.vec3(hair_bsdf_eval(b, wo, s.wi)[1] / pdf, wp.abs(pdf - s.pdf) / pdf, float(s.lobe))


@wp.kernel
def sample_dirs_kernel(m: HairMaterial, h: float, wo: wp.vec3, seed: int, out: wp.array[wp.vec3]):
    i = wp.tid()
    st = wp.rand_init(seed, i)
    out[i] = hair_bsdf_sample(hair_bsdf_setup(m, h), wo, wp.randf(st), wp.vec2(wp.randf(st), wp.randf(st))).wi


@wp.kernel
def pdf_grid_kernel(m: HairMaterial, h: float, wo: wp.vec3, nz: int, nphi: int, out: wp.array[float]):
    i = wp.tid()
    wi = stratified_sphere(i, nz, nphi, 0.5, 0.5)  # midpoint rule in (z, phi)
    out[i] = hair_bsdf_pdf(hair_bsdf_setup(m, h), wo, wi) * (4.0 * wp.pi / float(nz * nphi))


@wp.kernel
def mp_grid_kernel(v: float, sin_o: float, n: int, out: wp.array[float]):
    i = wp.tid()
    theta = -0.5 * wp.pi + wp.pi * (float(i) + 0.5) / float(n)
    c = wp.cos(theta)
    out[i] = mp(c, wp.sqrt(1.0 - sin_o * sin_o), wp.sin(theta), sin_o, v, mp_log_norm(v)) * c * wp.pi / float(n)


@wp.kernel
def random_queries_kernel(seed: int, bad: wp.array[int]):
    """Random and extreme inputs: h = +-1, theta = +-90 deg, betas at and past their clamps."""
    i = wp.tid()
    st = wp.rand_init(seed, i)
    m = HairMaterial()
    betas = wp.vec4(0.0, 0.01, 1.0, 2.0)
    m.beta_m = wp.randf(st)
    m.beta_n = wp.randf(st)
    if i % 3 == 0:
        m.beta_m = betas[(i / 3) % 4]
        m.beta_n = betas[(i / 12) % 4]
    m.eta = 1.0 + wp.randf(st)
    m.alpha = -10.0 + 20.0 * wp.randf(st)
    m.sigma_a = wp.vec3(wp.randf(st), 0.0, 50.0 * wp.randf(st))
    h = -1.0 + 2.0 * wp.randf(st)
    if i % 5 == 0:
        h = float((i / 5) % 3 - 1)
    wo = wp.sample_unit_sphere_surface(st)
    wi = wp.sample_unit_sphere_surface(st)
    if i % 7 == 0:
        wo = wp.vec3(float(2 * ((i / 7) % 2) - 1), 0.0, 0.0)
    if i % 11 == 0:
        wi = wp.vec3(float(2 * ((i / 11) % 2) - 1), 0.0, 0.0)
    b = hair_bsdf_setup(m, h)
    fp = hair_bsdf_eval_pdf(b, wo, wi)
    s = hair_bsdf_sample(b, wo, wp.randf(st), wp.vec2(wp.randf(st), wp.randf(st)))
    vals = wp.vec4(fp[0] + fp[1] + fp[2], fp[3], s.f[0] + s.f[1] + s.f[2] + s.pdf, s.wi[0] + s.wi[1] + s.wi[2])
    for k in range(4):
        if not wp.isfinite(vals[k]) or (k < 3 and vals[k] < 0.0):
            wp.atomic_add(bad, 0, 1)


@wp.kernel
def mirror_kernel(m: HairMaterial, h: float, wo: wp.vec3, out: wp.array[float]):
    # wo has no Y component, so Z is its normal-plane direction and the surface normal at the
    # hit is (0, h, sqrt(1 - h^2)); compare f at the mirror direction about n and about n(-h).
    b = hair_bsdf_setup(m, h)
    c = wp.sqrt(1.0 - h * h)
    n = wp.vec3(0.0, h, c)
    n_flip = wp.vec3(0.0, -h, c)
    out[0] = hair_bsdf_eval(b, wo, 2.0 * wp.dot(wo, n) * n - wo)[1]
    out[1] = hair_bsdf_eval(b, wo, 2.0 * wp.dot(wo, n_flip) * n_flip - wo)[1]
    frame = hair_frame(wp.vec3(0.0, 0.0, 2.0), wp.vec3(0.0, 1.0, 0.0))  # tangent +Z, viewer +Y
    out[2] = wp.determinant(frame)


def material(beta_m, beta_n, sigma_a=0.0, alpha=2.0):
    return hair_material({"sigma_a": sigma_a, "beta_m": beta_m, "beta_n": beta_n, "alpha": alpha})


def random_wo(k):
    v = np.random.default_rng(k).normal(size=3)
    return wp.vec3(*(v / np.linalg.norm(v)))


def uniform_estimate(m, wo, nz, nphi, nh, seed=0):
    n = nz * nphi * nh
    out = wp.empty(n, dtype=wp.vec3, device=DEVICE)
    wp.launch(uniform_kernel, n, [m, wo, nz, nphi, nh, seed, out], device=DEVICE)
    return out.numpy().astype(np.float64).mean(0)


def sampled(m, wo, n, seed=0):
    weight = wp.empty(n, dtype=wp.vec3, device=DEVICE)
    check = wp.empty(n, dtype=wp.vec3, device=DEVICE)
    wp.launch(sample_kernel, n, [m, wo, seed, weight, check], device=DEVICE)
    return weight.numpy().astype(np.float64), check.numpy().astype(np.float64)


def test01_create():
    m = hair_material({"eumelanin": 0.5, "pheomelanin": 0.2, "beta_n": 0.4})
    assert np.allclose(np.array(m.sigma_a), sigma_a_from_concentration(0.5, 0.2))
    assert np.allclose(np.array(hair_material({"color": (0.3, 0.2, 0.1)}).sigma_a),
                       sigma_a_from_reflectance((0.3, 0.2, 0.1), 0.3))
    # No input at all: pbrt-v4's default of eumelanin 1.3.
    assert np.allclose(np.array(hair_material().sigma_a), 1.3 * np.array([0.419, 0.697, 1.37]), rtol=1e-6)


@pytest.mark.parametrize("beta_m,beta_n", COMBOS)
def test02_white_furnace(beta_m, beta_n):
    avg = uniform_estimate(material(beta_m, beta_n), random_wo(int(beta_m * 10 + beta_n * 100)), 100, 100, 30)
    assert np.all((avg >= 0.95) & (avg <= 1.05)), avg


@pytest.mark.parametrize("beta_m,beta_n", COMBOS)
def test03_white_furnace_tight(beta_m, beta_n):
    avg = uniform_estimate(material(beta_m, beta_n), random_wo(int(beta_m * 10 + beta_n * 100)), 250, 250, 20, 1)
    assert np.all(np.abs(avg - 1.0) <= 0.01), avg


@pytest.mark.parametrize("beta_m,beta_n", COMBOS)
def test04_white_furnace_importance_sample(beta_m, beta_n):
    weight, _ = sampled(material(beta_m, beta_n), random_wo(int(beta_m * 10 + beta_n * 100)), 30000)
    avg = weight.mean(0)
    assert np.all((avg >= 0.99) & (avg <= 1.01)), avg


@pytest.mark.parametrize("beta_m,beta_n", [c for c in COMBOS if c[1] >= 0.4])
def test05_sampling_weights(beta_m, beta_n):
    weight, check = sampled(material(beta_m, beta_n), random_wo(7), 20000)
    # Per sample: the weight from sample() and eval*cos/pdf from the separate verbs agree, and
    # (sigma_a = 0, so sum A_p = 1) both are 1, within 1 %.
    assert np.all(np.abs(weight[:, 1] - 1.0) < 0.01)
    assert np.all(np.abs(check[:, 0] - 1.0) < 0.01)
    assert np.all(check[:, 1] < 0.01)


@pytest.mark.parametrize("beta_m,beta_n", COMBOS)
def test06_sampling_consistency(beta_m, beta_n):
    m = material(beta_m, beta_n, sigma_a=0.25)
    wo = random_wo(int(beta_m * 10 + beta_n * 100) + 1)
    importance = sampled(m, wo, 100000, seed=3)[0].mean(0)
    uniform = uniform_estimate(m, wo, 200, 200, 20, seed=4)
    assert np.all(np.abs(importance - uniform) / uniform < 0.05), (importance, uniform)


@pytest.mark.parametrize("beta_m,beta_n", COMBOS)
def test07_pdf_integrates_to_one(beta_m, beta_n):
    nz, nphi = 500, 1000
    out = wp.empty(nz * nphi, dtype=float, device=DEVICE)
    for h, k in [(0.0, 0), (0.73, 1), (-0.98, 2)]:
        wp.launch(pdf_grid_kernel, nz * nphi, [material(beta_m, beta_n), h, random_wo(k), nz, nphi, out], device=DEVICE)
        total = out.numpy().astype(np.float64).sum()
        assert abs(total - 1.0) < 2e-3, (h, total)


@pytest.mark.parametrize("beta_m", [0.01, 0.02, 0.05, 0.1, 0.3, 1.0])
def test08_mp_normalised_small_variance(beta_m):
    # beta_m = 0.01 gives v ~ 5e-5: I0(cos^2 / v) overflows float32, the log-space form must not.
    v = (0.726 * beta_m + 0.812 * beta_m**2 + 3.7 * beta_m**20) ** 2
    n = 200000
    out = wp.empty(n, dtype=float, device=DEVICE)
    for sin_o in [0.0, 0.5, -0.95]:
        wp.launch(mp_grid_kernel, n, [v, sin_o, n, out], device=DEVICE)
        assert abs(out.numpy().astype(np.float64).sum() - 1.0) < 1e-3, sin_o


def test09_random_queries_no_nan():
    bad = wp.zeros(1, dtype=int, device=DEVICE)
    wp.launch(random_queries_kernel, 1000000, [5, bad], device=DEVICE)
    assert bad.numpy()[0] == 0


def test10_r_lobe_is_the_cylinder_mirror():
    out = wp.empty(3, dtype=float, device=DEVICE)
    wo = wp.vec3(np.sin(0.3), 0.0, np.cos(0.3))
    wp.launch(mirror_kernel, 1, [material(0.05, 0.05, alpha=0.0), 0.5, wo, out], device=DEVICE)
    r_mirror, r_flipped, det = out.numpy()
    assert r_mirror > 100.0 * r_flipped, (r_mirror, r_flipped)
    assert abs(det - 1.0) < 1e-5  # hair_frame is a rotation (right-handed)


@pytest.mark.parametrize("beta_m,beta_n", COMBOS)
def test11_sampling_chi2(beta_m, beta_n):
    """Histogram of sampled directions vs the pdf integrated over the same (z, phi) bins."""
    m, h, wo = material(beta_m, beta_n), 0.37, random_wo(11)
    n, bz, bphi, sub = 50000, 10, 20, 50
    wi = wp.empty(n, dtype=wp.vec3, device=DEVICE)
    wp.launch(sample_dirs_kernel, n, [m, h, wo, 9, wi], device=DEVICE)
    d = wi.numpy().astype(np.float64)
    phi = np.mod(np.arctan2(d[:, 2], d[:, 1]), 2 * np.pi)
    observed = np.histogram2d(d[:, 0], phi, [bz, bphi], [[-1, 1], [0, 2 * np.pi]])[0]
    grid = wp.empty(bz * sub * bphi * sub, dtype=float, device=DEVICE)
    wp.launch(pdf_grid_kernel, grid.shape[0], [m, h, wo, bz * sub, bphi * sub, grid], device=DEVICE)
    expected = grid.numpy().astype(np.float64).reshape(bphi, sub, bz, sub).sum((1, 3)).T * n
    # Pool the bins expected to hold fewer than 5 samples, as Mitsuba's chi2 test does.
    small = expected < 5
    obs = np.append(observed[~small], observed[small].sum())
    exp = np.append(expected[~small], expected[small].sum())
    stat = np.sum((obs - exp) ** 2 / np.maximum(exp, 1e-12))
    p_value = scipy.stats.chi2.sf(stat, len(obs) - 1)
    assert p_value > 1e-3, (stat, len(obs), p_value)
