"""GGX sampling and energy against float64 quadrature and uniform-hemisphere estimates."""

import numpy as np
import pytest
import warp as wp

from warp_ltc.ggx import ggx_D, ggx_G1, ggx_eval, ggx_pdf, ggx_sample

N_THETA, N_PHI = 512, 1024  # midpoint quadrature over the hemisphere


@wp.kernel
def eval_grid(wo: wp.vec3, ax: float, ay: float, wi: wp.array[wp.vec3], f: wp.array[float], pdf: wp.array[float]):
    i = wp.tid()
    f[i] = ggx_eval(wo, wi[i], ax, ay)
    pdf[i] = ggx_pdf(wo, wi[i], ax, ay)


@wp.kernel
def sample_weights(wo: wp.vec3, ax: float, ay: float, seed: int, w: wp.array[float]):
    """f cos / pdf per VNDF sample; rays below the horizon weigh 0."""
    i = wp.tid()
    rng = wp.rand_init(seed, i)
    wi = ggx_sample(wo, ax, ay, wp.randf(rng), wp.randf(rng))
    p = ggx_pdf(wo, wi, ax, ay)
    w[i] = wp.where(p > 0.0, ggx_eval(wo, wi, ax, ay) * wi[2] / p, 0.0)


@wp.kernel
def uniform_weights(wo: wp.vec3, ax: float, ay: float, seed: int, w: wp.array[float]):
    i = wp.tid()
    rng = wp.rand_init(seed, i)
    z = wp.randf(rng)
    phi = 2.0 * wp.pi * wp.randf(rng)
    r = wp.sqrt(wp.max(0.0, 1.0 - z * z))
    wi = wp.vec3(r * wp.cos(phi), r * wp.sin(phi), z)
    w[i] = ggx_eval(wo, wi, ax, ay) * z * 2.0 * wp.pi


@wp.kernel
def visible_normal_density(wo: wp.vec3, ax: float, ay: float, h: wp.array[wp.vec3], out: wp.array[float]):
    i = wp.tid()
    out[i] = ggx_G1(wo, ax, ay) * wp.max(wp.dot(wo, h[i]), 0.0) * ggx_D(h[i], ax, ay) / wo[2]


def hemisphere_grid():
    ct = (np.arange(N_THETA) + 0.5) / N_THETA  # uniform in cos(theta): d(omega) = dcos dphi
    ph = (np.arange(N_PHI) + 0.5) / N_PHI * 2 * np.pi
    c, p = np.meshgrid(ct, ph, indexing="ij")
    s = np.sqrt(1 - c * c)
    dirs = np.stack([s * np.cos(p), s * np.sin(p), c], -1).reshape(-1, 3)
    return dirs, 2 * np.pi / (N_THETA * N_PHI)


def view(theta_deg):
    t = np.radians(theta_deg)
    return wp.vec3(np.sin(t) * 0.8, np.sin(t) * 0.6, np.cos(t))


CASES = [(30.0, 0.5, 0.5), (70.0, 0.2, 0.6), (85.0, 0.9, 0.05), (10.0, 0.05, 0.05)]


def quadrature(wo, ax, ay):
    dirs, dw = hemisphere_grid()
    f, pdf = wp.zeros(len(dirs), float), wp.zeros(len(dirs), float)
    wp.launch(eval_grid, len(dirs), inputs=[wo, ax, ay, wp.array(dirs.astype(np.float32), dtype=wp.vec3), f, pdf])
    return dirs, dw, f.numpy().astype(np.float64), pdf.numpy().astype(np.float64)


@pytest.mark.parametrize("theta,ax,ay", [c for c in CASES if min(c[1:]) >= 0.2])
def test_visible_normal_pdf_integrates_to_one(theta, ax, ay):
    dirs, dw = hemisphere_grid()
    out = wp.zeros(len(dirs), float)
    wp.launch(visible_normal_density, len(dirs), inputs=[view(theta), ax, ay, wp.array(dirs.astype(np.float32), dtype=wp.vec3), out])
    assert abs(out.numpy().astype(np.float64).sum() * dw - 1.0) < 2e-3


@pytest.mark.parametrize("theta,ax,ay", [c for c in CASES if min(c[1:]) >= 0.2])
def test_vndf_pdf_integrates_to_visible_fraction(theta, ax, ay):
    """The pdf integrates to the share of samples above the horizon, which the sample
    weights' zero count measures independently; for moderate roughness that is ~1."""
    dirs, dw, _, pdf = quadrature(view(theta), ax, ay)
    w = wp.zeros(200_000, float)
    wp.launch(sample_weights, len(w), inputs=[view(theta), ax, ay, 1, w])
    above = np.mean(w.numpy() > 0)
    assert abs(pdf.sum() * dw - above) < 5e-3


@pytest.mark.parametrize("theta,ax,ay", CASES)
def test_white_furnace_energy_at_most_one_and_matches_quadrature(theta, ax, ay):
    wo = view(theta)
    dirs, dw, f, _ = quadrature(wo, ax, ay)
    energy_quad = np.sum(f * dirs[:, 2]) * dw
    w = wp.zeros(400_000, float)
    wp.launch(sample_weights, len(w), inputs=[wo, ax, ay, 3, w])
    est, err = w.numpy().mean(), w.numpy().std() / np.sqrt(len(w))
    assert est <= 1.0 + 3 * err
    assert abs(est - energy_quad) < 4 * err + 2e-3 * energy_quad


@pytest.mark.parametrize("theta,ax,ay", [c for c in CASES if min(c[1:]) >= 0.2])
def test_vndf_estimate_matches_uniform_hemisphere_estimate(theta, ax, ay):
    wo = view(theta)
    a, b = wp.zeros(400_000, float), wp.zeros(400_000, float)
    wp.launch(sample_weights, len(a), inputs=[wo, ax, ay, 5, a])
    wp.launch(uniform_weights, len(b), inputs=[wo, ax, ay, 6, b])
    a, b = a.numpy().astype(np.float64), b.numpy().astype(np.float64)
    err = np.hypot(a.std() / np.sqrt(len(a)), b.std() / np.sqrt(len(b)))
    assert abs(a.mean() - b.mean()) < 4 * err
