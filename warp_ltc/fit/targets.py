"""The exact target lobe D G2 / (4 cos_v) * cos_l, sampled and integrated with warp_ltc.ggx.

Everything here runs as Warp kernels on the torch device; results reach torch through
wp.to_torch without copies.
"""

import numpy as np
import warp as wp

from warp_ltc.ggx import ggx_eval, ggx_G1, ggx_G2, ggx_sample_vndf, reflect


@wp.kernel
def _stratified_lobe(wo: wp.array[wp.vec3], ax: wp.array[float], ay: wp.array[float],
                     side: int, seed: int, dirs: wp.array2d[wp.vec3], weight: wp.array2d[float],
                     schlick: wp.array2d[float], value: wp.array2d[float]):
    """Jittered-stratified VNDF samples with their weights G2/G1 = lobe / pdf."""
    cell, k = wp.tid()
    state = wp.rand_init(seed, cell * side * side + k)
    u1 = (float(k % side) + wp.randf(state)) / float(side)
    u2 = (float(k // side) + wp.randf(state)) / float(side)
    v = wo[cell]
    h = ggx_sample_vndf(v, ax[cell], ay[cell], u1, u2)
    wi = reflect(v, h)
    w = 0.0
    f = 0.0
    if wi[2] > 0.0:
        w = ggx_G2(v, wi, ax[cell], ay[cell]) / ggx_G1(v, ax[cell], ay[cell])
        f = ggx_eval(v, wi, ax[cell], ay[cell]) * wi[2]
    m = 1.0 - wp.clamp(wp.dot(v, h), 0.0, 1.0)
    dirs[cell, k] = wi
    weight[cell, k] = w
    schlick[cell, k] = w * m * m * m * m * m
    value[cell, k] = f


@wp.kernel
def _accepted_lobe(wo: wp.array[wp.vec3], ax: wp.array[float], ay: wp.array[float], seed: int,
                   max_tries: int, dirs: wp.array2d[wp.vec3]):
    """Exact lobe samples: VNDF proposals accepted with probability G2/G1 (<= 1)."""
    cell, k = wp.tid()
    state = wp.rand_init(seed, cell * dirs.shape[1] + k)
    v = wo[cell]
    out = wp.vec3(0.0, 0.0, 1.0)
    for _ in range(max_tries):
        wi = reflect(v, ggx_sample_vndf(v, ax[cell], ay[cell], wp.randf(state), wp.randf(state)))
        if wi[2] > 0.0:
            out = wi
            if wp.randf(state) * ggx_G1(v, ax[cell], ay[cell]) < ggx_G2(v, wi, ax[cell], ay[cell]):
                break
    dirs[cell, k] = out


def _inputs(wo: np.ndarray, ax: np.ndarray, ay: np.ndarray, device: str):
    return (wp.array(wo.reshape(-1, 3), dtype=wp.vec3, device=device),
            wp.array(ax.reshape(-1), dtype=float, device=device),
            wp.array(ay.reshape(-1), dtype=float, device=device))


def stratified_lobe(wo: np.ndarray, ax: np.ndarray, ay: np.ndarray, side: int, seed: int,
                    device: str = "cpu") -> dict:
    """Per cell: side^2 directions, weights (mean = magnitude), Schlick-weighted weights
    (mean = fresnel term) and unnormalised lobe values, as torch tensors."""
    n = side * side
    ins = _inputs(wo, ax, ay, device)
    cells = ins[0].shape[0]
    out = {"dirs": wp.empty((cells, n), dtype=wp.vec3, device=device)}
    for key in ("weight", "schlick", "value"):
        out[key] = wp.empty((cells, n), dtype=float, device=device)
    wp.launch(_stratified_lobe, dim=(cells, n), inputs=[*ins, side, seed],
              outputs=[out["dirs"], out["weight"], out["schlick"], out["value"]], device=device)
    return {k: wp.to_torch(v) for k, v in out.items()}


def accepted_lobe(wo: np.ndarray, ax: np.ndarray, ay: np.ndarray, n: int, seed: int,
                  device: str = "cpu", max_tries: int = 256):
    """(cells, n, 3) torch tensor of exact samples of the normalised lobe."""
    ins = _inputs(wo, ax, ay, device)
    dirs = wp.empty((ins[0].shape[0], n), dtype=wp.vec3, device=device)
    wp.launch(_accepted_lobe, dim=dirs.shape, inputs=[*ins, seed, max_tries], outputs=[dirs],
              device=device)
    return wp.to_torch(dirs)


def magnitude_fresnel(wo: np.ndarray, ax: np.ndarray, ay: np.ndarray, side: int = 256,
                      seed: int = 7, device: str = "cpu") -> tuple[np.ndarray, np.ndarray]:
    """Integrals of the lobe and of the lobe times (1 - cos_d)^5, by stratified VNDF sampling
    (the weight G2/G1 is smooth in the sample coordinates, so stratification converges fast)."""
    shape = np.shape(ax)
    mag, fres = [], []
    flat = (wo.reshape(-1, 3), np.reshape(ax, -1), np.reshape(ay, -1))
    for s in range(0, flat[1].size, 256):  # chunks keep memory bounded for large `side`
        t = stratified_lobe(*(a[s:s + 256] for a in flat), side, seed + s, device)
        mag.append(t["weight"].double().mean(1).cpu().numpy())
        fres.append(t["schlick"].double().mean(1).cpu().numpy())
    return np.concatenate(mag).reshape(shape), np.concatenate(fres).reshape(shape)
