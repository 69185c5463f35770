"""Non-convex test solids for test_convex_decomposition.py, each with an inside test, so that
shading points can be drawn outside them. All wind counter-clockwise seen from outside."""

import numpy as np


def voxels(cells):
    """The boundary of a union of unit cubes: one quad (two triangles) per exposed cube face."""
    cells, verts, tris = set(map(tuple, cells)), {}, []
    for c in sorted(cells):
        for a in range(3):
            for s in (1, -1):
                n = list(c)
                n[a] += s
                if tuple(n) in cells:
                    continue
                base = np.array(c)
                base[a] += s > 0
                eu, ev = np.eye(3, dtype=int)[(a + 1) % 3], np.eye(3, dtype=int)[(a + 2) % 3]
                q = [base, base + eu, base + eu + ev, base + ev]  # eu x ev = +axis a
                i = [verts.setdefault(tuple(p), len(verts)) for p in (q if s > 0 else q[::-1])]
                tris += [(i[0], i[1], i[2]), (i[0], i[2], i[3])]
    p = np.array(sorted(verts, key=verts.get), np.float32)
    inside = lambda x: np.array([tuple(r) in cells for r in np.floor(x).astype(int)])
    return p, np.array(tris, np.int32), inside


def l_shape():
    return voxels([(0, 0, 0), (1, 0, 0), (0, 1, 0)])


def ring_of_boxes():
    return voxels([(i, j, 0) for i in range(3) for j in range(3) if (i, j) != (1, 1)])


def star_prism(n=5, outer=1.0, inner=0.4, h=0.5):
    """A 2n-gon star extruded along z, caps fanned from the centre."""
    ang = np.pi * np.arange(2 * n) / n
    radius = np.where(np.arange(2 * n) % 2 == 0, outer, inner)[:, None]
    ring, m = radius * np.c_[np.cos(ang), np.sin(ang)], 2 * n
    p = np.concatenate([np.c_[ring, np.zeros(m)], np.c_[ring, np.full(m, h)],
                        [[0, 0, 0], [0, 0, h]]])
    tris = []
    for i in range(m):
        j = (i + 1) % m
        tris += [(2 * m + 1, m + i, m + j), (2 * m, j, i), (i, j, m + j), (i, m + j, m + i)]

    def inside(x):
        hit = np.zeros(len(x), bool)
        for i in range(m):  # inside one fan triangle (centre, ring[i], ring[i + 1])
            w = np.linalg.solve(np.array([ring[i], ring[(i + 1) % m]]).T, x[:, :2].T).T
            hit |= (w >= 0).all(1) & (w.sum(1) <= 1)
        return hit & (x[:, 2] > 0) & (x[:, 2] < h)

    return p.astype(np.float32), np.array(tris, np.int32), inside


def torus(R=1.0, r=0.4, nu=24, nv=12):
    """A curved non-convex solid: its inner half is saddle-shaped."""
    U, V = np.meshgrid(2 * np.pi * np.arange(nu) / nu, 2 * np.pi * np.arange(nv) / nv,
                       indexing="ij")
    rho = R + r * np.cos(V)
    p = np.stack([rho * np.cos(U), rho * np.sin(U), r * np.sin(V)], -1)
    idx = lambda i, j: (i % nu) * nv + j % nv
    tris = []
    for i in range(nu):
        for j in range(nv):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            tris += [(a, b, c), (a, c, d)]
    # flat triangles between surface points may bulge past the true torus: keep a margin
    inside = lambda x: (np.hypot(x[:, 0], x[:, 1]) - R) ** 2 + x[:, 2] ** 2 < (1.05 * r) ** 2
    return p.reshape(-1, 3).astype(np.float32), np.array(tris, np.int32), inside


def open_frustum():
    """A triangular frustum without its small end, which opens downwards at z = 0: convex, a disk,
    every two facets adjacent, yet seen from below its three sides face the point and ring the
    opening (two loops)."""
    ang = 2 * np.pi * np.arange(3) / 3
    ring = np.c_[np.cos(ang), np.sin(ang)]
    p = np.concatenate([np.c_[ring, np.zeros(3)], np.c_[ring / 2, np.ones(3)]])
    p[:, 2] = 1 - p[:, 2]  # mirrored, so the winding below is reversed
    tris = [(0, 2, 1)] + [t for i in range(3) for t in ((i, (i + 1) % 3, 3 + (i + 1) % 3),
                                                        (i, 3 + (i + 1) % 3, 3 + i))]
    return p.astype(np.float32), np.array(tris, np.int32)[:, ::-1].copy()
