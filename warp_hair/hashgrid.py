"""Multi-resolution hash grid (Mueller et al. 2022) on positions in [0, 1]^3: the level layout
and the Warp kernels (forward, and the backward scatter-add). No torch here, so the path
tracer can import the layout without it; warp_hair.encoding wraps the kernels for autograd.

Level l has resolution N_l = floor(base * scale^l) cells per axis, hence (N_l + 1)^3
vertices. A level whose vertices fit the table is indexed densely (i + V*(j + V*k)), so it
has no collisions; finer levels use the spatial hash
    h(i, j, k) = (i * 1  xor  j * 2654435761  xor  k * 805459861) mod T
in uint32 arithmetic (T is a power of two, so "mod T" is a mask of the low bits, and the
low bits of the product are the same in int64, which is what the torch path uses).

Precision: positions are float32. At the finest default level (16 * 2^15 = 524288 cells)
x * N_l has an ulp of 1/16 cell, so the finest levels interpolate in steps of 1/16 of a
cell; they are far finer than any hair footprint, so this costs nothing measurable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

PRIME_Y = 2654435761
PRIME_Z = 805459861
_PY = wp.constant(wp.uint32(PRIME_Y))
_PZ = wp.constant(wp.uint32(PRIME_Z))


@dataclass(frozen=True)
class GridLayout:
    levels: int = 16
    table_size: int = 2**15  # entries per level; a power of two
    base_resolution: int = 16
    scale: float = 2.0
    features: int = 2

    def __post_init__(self) -> None:
        if self.table_size & (self.table_size - 1):
            raise ValueError(f"table_size must be a power of two, got {self.table_size}")

    def resolutions(self) -> np.ndarray:
        return np.array([int(np.floor(self.base_resolution * self.scale**l)) for l in range(self.levels)], dtype=np.int32)

    def dense(self) -> np.ndarray:
        """1 where a level's (N+1)^3 vertices fit its table and are indexed without hashing."""
        v = self.resolutions().astype(np.int64) + 1
        return (v**3 <= self.table_size).astype(np.int32)

    @property
    def out_dim(self) -> int:
        return self.levels * self.features


# ------------------------------------------------------------------------------ Warp kernels

@wp.func
def grid_index(i: int, j: int, k: int, res: int, dense: int, mask: wp.uint32) -> int:
    if dense != 0:
        v = res + 1
        return i + v * (j + v * k)
    h = wp.uint32(i) ^ (wp.uint32(j) * _PY) ^ (wp.uint32(k) * _PZ)
    return int(h & mask)


@wp.func
def cell_of(x: float, res: int) -> wp.vec2:
    """(lower vertex index, fraction) along one axis; x = 1 falls in the last cell."""
    s = wp.clamp(x, 0.0, 1.0) * float(res)
    c = wp.min(wp.floor(s), float(res - 1))
    return wp.vec2(c, s - c)


@wp.func
def corner_weight(cx: wp.vec2, cy: wp.vec2, cz: wp.vec2, c: int) -> float:
    """Trilinear weight of cell corner c (bit 0: +x, bit 1: +y, bit 2: +z)."""
    wx = wp.where((c & 1) == 1, cx[1], 1.0 - cx[1])
    wy = wp.where(((c >> 1) & 1) == 1, cy[1], 1.0 - cy[1])
    wz = wp.where(((c >> 2) & 1) == 1, cz[1], 1.0 - cz[1])
    return wx * wy * wz


@wp.func
def corner_index(cx: wp.vec2, cy: wp.vec2, cz: wp.vec2, c: int, res: int, dense: int, mask: wp.uint32) -> int:
    """Table row of cell corner c, as corner_weight numbers the corners."""
    return grid_index(int(cx[0]) + (c & 1), int(cy[0]) + ((c >> 1) & 1), int(cz[0]) + ((c >> 2) & 1), res, dense, mask)


@wp.kernel
def hashgrid_forward_kernel(
    pos: wp.array2d[wp.float32], table: wp.array3d[wp.float32], res: wp.array[wp.int32], dense: wp.array[wp.int32],
    out: wp.array2d[wp.float32],
):
    n, lvl = wp.tid()
    r = res[lvl]
    d = dense[lvl]
    mask = wp.uint32(table.shape[1] - 1)
    cx = cell_of(pos[n, 0], r)
    cy = cell_of(pos[n, 1], r)
    cz = cell_of(pos[n, 2], r)
    nf = table.shape[2]
    for f in range(nf):
        out[n, lvl * nf + f] = 0.0
    for c in range(8):
        w = corner_weight(cx, cy, cz, c)
        idx = corner_index(cx, cy, cz, c, r, d, mask)
        for f in range(nf):
            out[n, lvl * nf + f] += w * table[lvl, idx, f]


@wp.kernel
def hashgrid_backward_kernel(
    pos: wp.array2d[wp.float32], grad_out: wp.array2d[wp.float32], res: wp.array[wp.int32], dense: wp.array[wp.int32],
    grad_table: wp.array3d[wp.float32],
):
    """Scatter-add of d loss / d table; positions get no gradient (they are data)."""
    n, lvl = wp.tid()
    r = res[lvl]
    d = dense[lvl]
    mask = wp.uint32(grad_table.shape[1] - 1)
    cx = cell_of(pos[n, 0], r)
    cy = cell_of(pos[n, 1], r)
    cz = cell_of(pos[n, 2], r)
    nf = grad_table.shape[2]
    for c in range(8):
        w = corner_weight(cx, cy, cz, c)
        idx = corner_index(cx, cy, cz, c, r, d, mask)
        for f in range(nf):
            wp.atomic_add(grad_table, lvl, idx, f, w * grad_out[n, lvl * nf + f])
