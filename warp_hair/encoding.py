"""Input encoding for the neural hair radiance (torch): hash grid on position, one-blob on
direction and tangent. Only the hair-neural method imports this module (torch is heavy).

Inputs are remapped to [0, 1] first: position by the scene bounds, the unit vectors omega and t
component-wise by (v + 1) / 2. Raw [-1, 1] components would alias: every negative value would
clamp into the first bin of a [0, 1] one-blob, so -0.2 and -0.9 would look the same.

One-blob (Mueller et al. 2019) here uses a tent kernel on k nodes at i / (k - 1): bin i gets
max(0, 1 - |v (k - 1) - i|). Unlike the Gaussian blob its weights are a partition of unity
(they sum to exactly 1 for every v), it is continuous, and it reproduces v linearly
(sum_i w_i * i / (k - 1) = v), so no value of v is favoured and none aliases.

The hash grid has two interchangeable backends with the same numbers (tested): "torch" (8
gathers per level through F.embedding, autograd does the backward) and "warp" (the kernels of
warp_hair.hashgrid: one thread per record and level, backward by atomic scatter-add). Which one
is faster is measured by benchmarks/neural_encoding.py; `default_backend` records the result.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
import warp as wp

from .hashgrid import PRIME_Y, PRIME_Z, GridLayout, hashgrid_backward_kernel, hashgrid_forward_kernel

ONE_BLOB_BINS = 4


def default_backend(device: torch.device) -> str:
    """The faster backend per benchmarks/neural_encoding.py. CPU, 2026-12-13, AMD EPYC, one
    torch thread, 16384 records: forward 117 ms (torch) vs 23 ms (warp), forward + backward
    443 vs 58 ms, full trainer step 588 vs 100 ms. NVIDIA H100, 2026-12-21 (84c25be, torch 2.11,
    benchmarks/RESULTS.md): 16384 records, forward + backward 7.17 vs 1.17 ms, trainer step
    9.33 vs 3.69 ms; 262144 records, 20.1 vs 1.59 ms and 23.4 vs 4.95 ms."""
    return "warp"


def one_blob(v: torch.Tensor, bins: int = ONE_BLOB_BINS) -> torch.Tensor:
    """(n, m) values in [0, 1] -> (n, m * bins) tent-kernel one-blob weights."""
    s = v.clamp(0.0, 1.0).unsqueeze(-1) * (bins - 1)
    nodes = torch.arange(bins, device=v.device, dtype=v.dtype)
    return (1.0 - (s - nodes).abs()).clamp_min(0.0).flatten(1)


def vertex_index(ijk: torch.Tensor, res: torch.Tensor, dense: torch.Tensor, table_size: int) -> torch.Tensor:
    """(n, L, 3) int64 vertex coordinates -> (n, L) table rows (dense or hashed per level)."""
    i, j, k = ijk.unbind(-1)
    v = res + 1
    dense_idx = i + v * (j + v * k)
    hashed = (i ^ (j * PRIME_Y) ^ (k * PRIME_Z)) & (table_size - 1)
    return torch.where(dense.bool(), dense_idx, hashed)


def hashgrid_torch(pos01: torch.Tensor, table: torch.Tensor, res: torch.Tensor, dense: torch.Tensor) -> torch.Tensor:
    """(n, 3) positions in [0, 1], (L, T, F) table -> (n, L * F) trilinear features."""
    L, T, nf = table.shape
    s = pos01.clamp(0.0, 1.0).unsqueeze(1) * res.to(pos01.dtype).view(1, L, 1)  # (n, L, 3)
    c = torch.minimum(torch.floor(s), (res - 1).to(pos01.dtype).view(1, L, 1))
    frac = s - c
    c = c.long()
    level_base = (torch.arange(L, device=pos01.device) * T).view(1, L)
    flat = table.reshape(L * T, nf)
    out = torch.zeros(pos01.shape[0], L, nf, device=pos01.device, dtype=table.dtype)
    for corner in range(8):
        bit = torch.tensor([corner & 1, (corner >> 1) & 1, (corner >> 2) & 1], device=pos01.device)
        w = torch.where(bit.bool(), frac, 1.0 - frac).prod(-1)  # (n, L)
        rows = vertex_index(c + bit, res.view(1, L), dense.view(1, L), T) + level_base
        out = out + w.unsqueeze(-1) * F.embedding(rows, flat)
    return out.flatten(1)


def _warp_args(t: torch.Tensor):
    return wp.from_torch(t.contiguous(), return_ctype=True)


class _WarpHashGrid(torch.autograd.Function):
    """The Warp kernels as an autograd op; tensors are handed over zero-copy, on torch's stream."""

    @staticmethod
    def forward(ctx, pos01, table, res, dense):
        wp.init()  # device_from_torch needs the runtime; a no-op once it is up
        pos01 = pos01.clamp(0.0, 1.0).contiguous()
        out = torch.empty(pos01.shape[0], table.shape[0] * table.shape[2], device=pos01.device, dtype=table.dtype)
        dev = wp.device_from_torch(pos01.device)
        stream = wp.stream_from_torch(pos01.device) if dev.is_cuda else None
        wp.launch(hashgrid_forward_kernel, dim=(pos01.shape[0], table.shape[0]), device=dev, stream=stream,
                  inputs=[_warp_args(pos01), _warp_args(table.detach()), _warp_args(res), _warp_args(dense)],
                  outputs=[_warp_args(out)])
        ctx.save_for_backward(pos01, res, dense)
        ctx.table_shape = table.shape
        return out

    @staticmethod
    def backward(ctx, grad_out):
        pos01, res, dense = ctx.saved_tensors
        grad_table = torch.zeros(ctx.table_shape, device=pos01.device, dtype=grad_out.dtype)
        dev = wp.device_from_torch(pos01.device)
        stream = wp.stream_from_torch(pos01.device) if dev.is_cuda else None
        wp.launch(hashgrid_backward_kernel, dim=(pos01.shape[0], ctx.table_shape[0]), device=dev, stream=stream,
                  inputs=[_warp_args(pos01), _warp_args(grad_out.contiguous()), _warp_args(res), _warp_args(dense)],
                  outputs=[_warp_args(grad_table)])
        return None, grad_table, None, None


class HashGrid(torch.nn.Module):
    def __init__(self, layout: GridLayout = GridLayout(), backend: str = "torch", generator: torch.Generator | None = None):
        super().__init__()
        if backend not in ("torch", "warp"):
            raise ValueError(f"hash grid backend must be 'torch' or 'warp', got {backend!r}")
        self.layout = layout
        self.backend = backend
        # Small uniform init (as in instant-NGP): features start near zero so the MLP first
        # sees mostly the directional inputs, and the grid grows only where data lands.
        init = torch.rand(layout.levels, layout.table_size, layout.features, generator=generator) * 2e-4 - 1e-4
        self.table = torch.nn.Parameter(init)
        self.register_buffer("res", torch.from_numpy(layout.resolutions()))
        self.register_buffer("dense", torch.from_numpy(layout.dense()))

    def forward(self, pos01: torch.Tensor) -> torch.Tensor:
        if self.backend == "warp":
            return _WarpHashGrid.apply(pos01, self.table, self.res, self.dense)
        return hashgrid_torch(pos01, self.table, self.res, self.dense)


class HitEncoding(torch.nn.Module):
    """[hash grid(position) | one-blob(omega) | one-blob(t)]: 16*2 + 3*4 + 3*4 = 56 features."""

    def __init__(self, layout: GridLayout = GridLayout(), backend: str = "torch", generator: torch.Generator | None = None):
        super().__init__()
        self.grid = HashGrid(layout, backend, generator)
        self.out_dim = layout.out_dim + 6 * ONE_BLOB_BINS

    def forward(self, pos01: torch.Tensor, dirs01: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.grid(pos01), one_blob(dirs01)], dim=1)
