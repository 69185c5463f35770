"""Fitted LTC tables (warp_ltc/data/*.npz, written by `python -m warp_ltc.fit`) and lookups.

Each lookup returns an `LtcLobe`: `minv` maps local-frame directions (normal +Z, tangent +X,
alpha_x along X) to the cosine's space, and specular = F0 * magnitude + (1 - F0) * fresnel.
`minv` always has det > 0, so polygon winding is preserved, and it is continuous in the view
direction across every symmetry fold. Inputs out of range (or NaN) are clamped.
"""

import json
from pathlib import Path

import numpy as np
import warp as wp

from .fit.grid import ALPHA_MIN, ANISO_N, COS_MIN, ISO_N

DATA = Path(__file__).resolve().parent / "data"


@wp.struct
class LtcLobe:
    minv: wp.mat33
    magnitude: float
    fresnel: float


@wp.struct
class IsoTable:
    minv: wp.array2d(dtype=wp.vec4)  # [t, r] -> (a, b, c, d) of [[a, 0, b], [0, 1, 0], [c, 0, d]]
    amp: wp.array2d(dtype=wp.vec2)  # (magnitude, fresnel)


@wp.struct
class AnisoTable:
    m: wp.array4d(dtype=wp.mat33)  # [i, j, k, l]: forward M, local or view frame (warp_ltc.fit.refine)
    amp: wp.array4d(dtype=wp.vec2)
    alpha_power: float  # the alpha_x axis: alpha_x^alpha_power = i / (n - 1) (fit/grid.py)
    lambda_power: float  # the ratio axis: (alpha_y / alpha_x)^lambda_power = j / (n - 1)
    local_blend: int  # 1: m holds local-frame M, blended as stored (metadata "blend": "local")


@wp.func
def _unit(x: float) -> float:
    """Clamp to [0, 1]; NaN -> 0 (comparisons with NaN are false)."""
    if x >= 0.0:
        return wp.min(x, 1.0)
    return 0.0


@wp.func
def _cell(u: float, n: int):
    """Cell index and fraction of u in [0, 1] on an n-node axis."""
    f = _unit(u) * float(n - 1)
    i = wp.min(int(f), n - 2)
    return i, f - float(i)


@wp.func
def _roughness(alpha: float) -> float:
    if alpha >= ALPHA_MIN:
        return wp.sqrt(wp.min(alpha, 1.0))
    return wp.sqrt(ALPHA_MIN)


@wp.func
def _first_node(v: float, v0: float, u1: float) -> float:
    """Table coordinate of v on an axis whose first node was fitted at the clamp value v0
    rather than 0: linear from v0 to the second node u1, so every node maps onto itself."""
    if v0 < u1 and v < u1:
        return wp.max(v - v0, 0.0) / (u1 - v0) * u1
    return v


@wp.func
def _power_axis(x: float, x0: float, power: float, u1: float) -> float:
    """Table coordinate x^power on an axis whose first node was fitted at x0^power (_first_node).
    power 0.5 takes wp.sqrt, as every table up to v1.4 was looked up."""
    v = wp.sqrt(x)
    v0 = wp.sqrt(x0)
    if power != 0.5:
        v = wp.pow(x, power)
        v0 = wp.pow(x0, power)
    return _first_node(v, wp.min(v0, 1.0), u1)


@wp.func
def _t_of(cos_theta: float, n: int) -> float:
    """sqrt(1 - cos) as a coordinate; the last row was fitted at COS_MIN, so stretch onto it."""
    t = wp.sqrt(1.0 - wp.max(_unit(cos_theta), COS_MIN))
    last = float(n - 2) / float(n - 1)
    if t > last:
        return last + (t - last) / (wp.sqrt(1.0 - COS_MIN) - last) * (1.0 - last)
    return t


@wp.func
def _rot_z(c: float, s: float) -> wp.mat33:
    return wp.mat33(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)


@wp.func
def _safe_dir(wo: wp.vec3) -> wp.vec3:
    """Unit view vector; the normal for zero-length or NaN input."""
    l2 = wp.dot(wo, wo)
    if l2 > 1.0e-20 and l2 < 1.0e30:
        return wo / wp.sqrt(l2)
    return wp.vec3(0.0, 0.0, 1.0)


@wp.func
def ltc_iso_view(tab: IsoTable, cos_theta: float, alpha: float) -> LtcLobe:
    """Bilinear iso lookup; minv is in the view frame (view in the xz-plane towards +x)."""
    n = tab.minv.shape[0]
    t, ft = _cell(_t_of(cos_theta, n), n)
    r, fr = _cell(_first_node(_roughness(alpha), wp.sqrt(ALPHA_MIN), 1.0 / float(n - 1)), n)
    m = wp.lerp(wp.lerp(tab.minv[t, r], tab.minv[t, r + 1], fr),
                wp.lerp(tab.minv[t + 1, r], tab.minv[t + 1, r + 1], fr), ft)
    a = wp.lerp(wp.lerp(tab.amp[t, r], tab.amp[t, r + 1], fr),
                wp.lerp(tab.amp[t + 1, r], tab.amp[t + 1, r + 1], fr), ft)
    out = LtcLobe()
    out.minv = wp.mat33(m[0], 0.0, m[1], 0.0, 1.0, 0.0, m[2], 0.0, m[3])
    out.magnitude = a[0]
    out.fresnel = a[1]
    return out


@wp.func
def ltc_iso_lookup(tab: IsoTable, wo: wp.vec3, alpha: float) -> LtcLobe:
    """Iso lookup for a local-frame view wo: R(phi) Minv_view R(-phi). The left rotation is an
    LTC ambiguity; it makes minv continuous at normal incidence, where phi is undefined."""
    w = _safe_dir(wo)
    out = ltc_iso_view(tab, w[2], alpha)
    s = wp.sqrt(w[0] * w[0] + w[1] * w[1])
    if s > 1.0e-12:
        rot = _rot_z(w[0] / s, w[1] / s)
        out.minv = rot * out.minv * wp.transpose(rot)
    return out


@wp.func
def _aniso_corner(tab: AnisoTable, i: int, j: int, k: int, l: int, f: wp.vec4, r: wp.mat33) -> wp.mat33:
    """Bilinear over (k, l) at fixed (i, j), in the blend's frame (r: local to view, I for a local
    blend). The theta_v = 0 row is stored in the local frame (phi-independent, diagonal), so it
    is turned to the query azimuth exactly."""
    b = wp.lerp(tab.m[i, j, k + 1, l], tab.m[i, j, k + 1, l + 1], f[3])
    a = wp.transpose(r) * tab.m[i, j, 0, 0] * r
    if k > 0:
        a = wp.lerp(tab.m[i, j, k, l], tab.m[i, j, k, l + 1], f[3])
    return wp.lerp(a, b, f[2])


@wp.func
def _amp_corner(tab: AnisoTable, i: int, j: int, k: int, l: int, f: wp.vec4) -> wp.vec2:
    a = wp.lerp(tab.amp[i, j, k, l], tab.amp[i, j, k, l + 1], f[3])
    b = wp.lerp(tab.amp[i, j, k + 1, l], tab.amp[i, j, k + 1, l + 1], f[3])
    return wp.lerp(a, b, f[2])


@wp.func
def ltc_aniso_canonical(tab: AnisoTable, rx: float, lam: float, t: float, u_phi: float) -> LtcLobe:
    """Quadrilinear lookup at table coordinates in [0, 1]: alpha_x^alpha_power, (ay/ax)^lambda_power,
    sqrt(1 - cos theta_v), phi_v / (pi/2). A view-blend table (up to v1.4) holds forward M in the view frame
    (local M = R(phi_v) M_view R(-phi_v); the left R is an LTC ambiguity), so the blend follows
    the lobe as it turns with the view; minv = M^-1 in the local frame. A local-blend table
    (`local_blend`, KT 2022's way, shipped since v1.5) holds local M and blends it as stored: the
    same code with R = I."""
    n = tab.m.shape[0]
    i, fi = _cell(rx, n)
    j, fj = _cell(lam, n)
    k, fk = _cell(t, n)
    l, fl = _cell(u_phi, n)
    f = wp.vec4(fi, fj, fk, fl)
    phi = _unit(u_phi) * (0.5 * wp.pi)
    r = _rot_z(wp.cos(phi), wp.sin(phi))
    if tab.local_blend != 0:
        r = wp.identity(n=3, dtype=float)
    m = wp.lerp(wp.lerp(_aniso_corner(tab, i, j, k, l, f, r), _aniso_corner(tab, i, j + 1, k, l, f, r), fj),
                wp.lerp(_aniso_corner(tab, i + 1, j, k, l, f, r), _aniso_corner(tab, i + 1, j + 1, k, l, f, r), fj), fi)
    a = wp.lerp(wp.lerp(_amp_corner(tab, i, j, k, l, f), _amp_corner(tab, i, j + 1, k, l, f), fj),
                wp.lerp(_amp_corner(tab, i + 1, j, k, l, f), _amp_corner(tab, i + 1, j + 1, k, l, f), fj), fi)
    # Between very different degenerate cells (alpha_y ~ 0 at grazing) the blend of two
    # positive-determinant matrices can flip orientation; use the nearest node there.
    if not (wp.determinant(m) > 1.0e-9 * wp.ddot(m, m) * wp.sqrt(wp.ddot(m, m))):
        kn = k + int(fk + 0.5)
        m = tab.m[i + int(fi + 0.5), j + int(fj + 0.5), kn, l + int(fl + 0.5)]
        if kn == 0:
            m = wp.transpose(r) * m * r
    out = LtcLobe()
    out.minv = wp.inverse(r * m * wp.transpose(r))
    out.magnitude = a[0]
    out.fresnel = a[1]
    return out


@wp.func
def ltc_aniso_lookup(tab: AnisoTable, wo: wp.vec3, alpha_x: float, alpha_y: float) -> LtcLobe:
    """Aniso lookup for a local-frame view wo, folded into alpha_x >= alpha_y, phi in [0, pi/2].

    The fold S (an x/y swap, then mirrors of x and y) maps wo into the table's quadrant; the
    result is S^T Minv S. The left S^T is an LTC ambiguity that keeps det > 0 (no winding
    change for the caller), and the table is symmetric on its fold planes, so this is
    continuous across them.
    """
    w = _safe_dir(wo)
    ax = _roughness(alpha_x) * _roughness(alpha_x)
    ay = _roughness(alpha_y) * _roughness(alpha_y)
    s = wp.identity(n=3, dtype=float)
    if ax < ay:
        s = wp.mat33(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        tmp = ax
        ax = ay
        ay = tmp
    wc = s * w
    if wc[0] < 0.0:
        s = wp.mat33(-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0) * s
    if wc[1] < 0.0:
        s = wp.mat33(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0) * s
    wc = s * w
    u_phi = wp.atan2(wc[1], wc[0]) / (0.5 * wp.pi)
    n = tab.m.shape[0]
    u1 = 1.0 / float(n - 1)
    rx = _power_axis(ax, ALPHA_MIN, tab.alpha_power, u1)
    lam = _power_axis(ay / ax, ALPHA_MIN / ax, tab.lambda_power, u1)
    out = ltc_aniso_canonical(tab, rx, lam, _t_of(wc[2], n), u_phi)
    out.minv = wp.transpose(s) * out.minv * s
    return out


@wp.kernel
def _iso_batch(tab: IsoTable, wo: wp.array[wp.vec3], alpha: wp.array[float],
               minv: wp.array[wp.mat33], amp: wp.array[wp.vec2]):
    i = wp.tid()
    r = ltc_iso_lookup(tab, wo[i], alpha[i])
    minv[i] = r.minv
    amp[i] = wp.vec2(r.magnitude, r.fresnel)


@wp.kernel
def _aniso_batch(tab: AnisoTable, wo: wp.array[wp.vec3], ax: wp.array[float],
                 ay: wp.array[float], minv: wp.array[wp.mat33], amp: wp.array[wp.vec2]):
    i = wp.tid()
    r = ltc_aniso_lookup(tab, wo[i], ax[i], ay[i])
    minv[i] = r.minv
    amp[i] = wp.vec2(r.magnitude, r.fresnel)


def read_table(kind: str, path: Path | None = None) -> dict:
    """The arrays of ltc_{kind}.npz ('iso' or 'aniso') and its metadata under 'meta'."""
    with np.load(path or DATA / f"ltc_{kind}.npz") as f:
        out = {k: f[k] for k in f.files}
    out["meta"] = json.loads(str(out["meta"]))
    return out


def iso_table(minv4: np.ndarray, magnitude: np.ndarray, fresnel: np.ndarray,
              device: str | None = None) -> IsoTable:
    det = minv4[..., 0] * minv4[..., 3] - minv4[..., 1] * minv4[..., 2]
    if not (np.isfinite(minv4).all() and (det > 0).all()):
        raise ValueError("iso LTC table has non-finite or non-positive-determinant cells")
    tab = IsoTable()
    tab.minv = wp.array(np.asarray(minv4, np.float32), dtype=wp.vec4, device=device)
    tab.amp = wp.array(np.stack([magnitude, fresnel], -1).astype(np.float32), dtype=wp.vec2,
                       device=device)
    return tab


def aniso_table(m: np.ndarray, magnitude: np.ndarray, fresnel: np.ndarray,
                device: str | None = None, alpha_power: float = 0.5, lambda_power: float = 0.5,
                blend: str = "view") -> AnisoTable:
    """m: the forward matrices (n, n, n, n, 3, 3) stored as ltc_aniso.npz['m'], in the view frame
    (blend "view", up to v1.4) or the local frame (blend "local"); alpha_power, lambda_power: its
    alpha_x and ratio axes (the metadata's "alpha_power" and "lambda_power"; 0.5, roughness and
    sqrt(alpha_y / alpha_x), up to v1.4)."""
    if not (np.isfinite(m).all() and (np.linalg.det(m) > 0).all()):
        raise ValueError("aniso LTC table has non-finite or non-positive-determinant cells")
    if not 0.0 < alpha_power <= 1.0:
        raise ValueError(f"aniso LTC table: alpha_power must be in (0, 1], got {alpha_power!r}")
    if not 0.0 < lambda_power <= 1.0:
        raise ValueError(f"aniso LTC table: lambda_power must be in (0, 1], got {lambda_power!r}")
    if blend not in ("view", "local"):
        raise ValueError(f"aniso LTC table: blend must be 'view' or 'local', got {blend!r}")
    tab = AnisoTable()
    tab.local_blend = int(blend == "local")
    tab.alpha_power = float(alpha_power)
    tab.lambda_power = float(lambda_power)
    tab.m = wp.array(np.asarray(m, np.float32), dtype=wp.mat33, device=device)
    tab.amp = wp.array(np.stack([magnitude, fresnel], -1).astype(np.float32), dtype=wp.vec2,
                       device=device)
    return tab


def load_iso_table(device: str | None = None, path: Path | None = None) -> IsoTable:
    d = read_table("iso", path)
    assert d["minv"].shape == (ISO_N, ISO_N, 4)
    return iso_table(d["minv"], d["magnitude"], d["fresnel"], device)


def load_aniso_table(device: str | None = None, path: Path | None = None) -> AnisoTable:
    d = read_table("aniso", path)
    assert d["m"].shape == (ANISO_N,) * 4 + (3, 3)
    meta = d["meta"]
    return aniso_table(d["m"], d["magnitude"], d["fresnel"], device, float(meta.get("alpha_power", 0.5)),
                       float(meta.get("lambda_power", 0.5)), meta.get("blend", "view"))


def _run(kernel, tab, wo: np.ndarray, alphas: list[np.ndarray], device):
    wo = np.asarray(wo, np.float32).reshape(-1, 3)
    ins = [wp.array(wo, dtype=wp.vec3, device=device)]
    ins += [wp.array(np.broadcast_to(a, len(wo)).astype(np.float32), dtype=float, device=device)
            for a in alphas]
    minv = wp.empty(len(wo), dtype=wp.mat33, device=device)
    amp = wp.empty(len(wo), dtype=wp.vec2, device=device)
    wp.launch(kernel, dim=len(wo), inputs=[tab, *ins], outputs=[minv, amp], device=device)
    a = amp.numpy()
    return minv.numpy(), a[:, 0], a[:, 1]


def lookup_iso(tab: IsoTable, wo: np.ndarray, alpha, device: str | None = None):
    """Host batch of ltc_iso_lookup: (minv (n, 3, 3), magnitude (n,), fresnel (n,))."""
    return _run(_iso_batch, tab, wo, [alpha], device)


def lookup_aniso(tab: AnisoTable, wo: np.ndarray, alpha_x, alpha_y, device: str | None = None):
    """Host batch of ltc_aniso_lookup: (minv (n, 3, 3), magnitude (n,), fresnel (n,))."""
    return _run(_aniso_batch, tab, wo, [alpha_x, alpha_y], device)
