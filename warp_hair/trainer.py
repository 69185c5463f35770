"""Online trainer for sigma: Warp arrays in, Warp arrays out, torch in between (zero-copy).

Every array crosses with wp.to_torch (a view of the same memory, CPU or CUDA), so a step or an
inference is a handful of device launches and never a host copy. The loss of a step comes back
as a 0-d device tensor: float(loss) is the caller's choice of when to synchronise.
On CUDA, launch the Warp kernels that fill the inputs on torch's current stream
(`with wp.ScopedStream(wp.stream_from_torch(device))`; render_hair_neural uses online.loop_stream), or
synchronise first: Warp's own stream is not ordered with torch's.

Determinism: the same seed gives bit-identical weights on CPU (tested). On CUDA the Warp
backward's float atomics sum in no fixed order, so weights agree only to rounding there.

Non-finite records (a target E or an input with NaN/Inf in any component) are dropped, not
clamped: they get weight 0 in the loss, so the loss and its gradient equal those of the finite
records alone, and they are counted on the device (`nonfinite` reads the count, one sync).
Dropping keeps the estimator of E unbiased except for the rejected paths, which is what
hair-pt does with its rejected samples too; clamping would invent a value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import warp as wp

from .encoding import default_backend
from .hashgrid import GridLayout
from .mlp import RadianceMLP, relative_l2

INFER_CHUNK = 1 << 18  # records per inference launch: bounds the encoding's scratch memory


@dataclass
class HitFeatures:
    """Primary hair hits, one record per entry: world position x1, omega = unit vector from x1
    towards the camera (x0 - x1 normalised), t1 = unit fibre tangent at x1."""

    position: wp.array
    direction: wp.array
    tangent: wp.array

    def __len__(self) -> int:
        return self.position.shape[0]


def vec3_view(a: wp.array) -> torch.Tensor:
    """(n,) wp.vec3 array -> (n, 3) float32 tensor on the same memory."""
    return wp.to_torch(a, requires_grad=False)


class OnlineTrainer:
    def __init__(self, scene_bounds: tuple, device: str = "cpu", seed: int = 0, lr: float = 1e-2,
                 decay: float = 0.999, batch: int = 16384, lr_min: float = 1e-4,
                 layout: GridLayout = GridLayout(), backend: str | None = None, output: str = "softplus"):
        """scene_bounds: (lo, hi) world-space corners used to map positions to [0, 1]^3.
        The learning rate after k steps is max(lr * decay^k, lr_min): a fast start, then a
        floor so the network keeps following the (changing) online targets. output: the
        network's last activation (mlp.RadianceMLP)."""
        self.device = torch.device(wp.device_to_torch(device))
        lo, hi = (torch.as_tensor(np.asarray(b, dtype=np.float32).reshape(3)) for b in scene_bounds)
        self.lo = lo.to(self.device)
        self.inv_extent = (1.0 / (hi - lo).clamp_min(1e-12)).to(self.device)
        self.backend = backend or default_backend(self.device)
        self.model = RadianceMLP(layout, self.backend, seed, output).to(self.device)
        self.batch = int(batch)
        self.seed = int(seed)
        self.steps = 0
        # eps 1e-15: hash-table rows see sparse gradients, and a large eps would stall them.
        # fused on CUDA: one kernel for all ~1M parameters instead of a launch per tensor op.
        self.opt = torch.optim.Adam(self.model.parameters(), lr=lr, betas=(0.9, 0.99), eps=1e-15,
                                    fused=self.device.type == "cuda")
        self.sched = torch.optim.lr_scheduler.LambdaLR(self.opt, lambda k: max(decay**k, lr_min / lr))
        self._nonfinite = torch.zeros((), dtype=torch.int64, device=self.device)

    # ---------------------------------------------------------------- tensors from Warp arrays
    def encode_inputs(self, f: HitFeatures) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """-> (pos01 (n, 3), dirs01 (n, 6), finite (n,) bool); dirs are [omega | t] in [0, 1]."""
        p, w, t = vec3_view(f.position), vec3_view(f.direction), vec3_view(f.tangent)
        finite = torch.isfinite(p).all(1) & torch.isfinite(w).all(1) & torch.isfinite(t).all(1)
        pos01 = ((p - self.lo) * self.inv_extent).nan_to_num(0.0, 0.0, 0.0)
        dirs01 = (torch.cat([w, t], dim=1) * 0.5 + 0.5).nan_to_num(0.5, 0.5, 0.5)
        return pos01, dirs01, finite

    @property
    def nonfinite(self) -> int:
        return int(self._nonfinite.item())

    @property
    def lr(self) -> float:
        return self.opt.param_groups[0]["lr"]

    # ---------------------------------------------------------------- training and inference
    def step(self, inputs: HitFeatures, targets: wp.array, mask: wp.array | None = None) -> torch.Tensor:
        """One Adam step on the records (at most `batch`; the rest are ignored). mask (int32,
        optional): records with 0 are skipped without being counted (e.g. primary hit not hair)."""
        pos01, dirs01, finite = self.encode_inputs(inputs)
        tgt = vec3_view(targets)
        n = min(pos01.shape[0], self.batch)
        pos01, dirs01, finite, tgt = pos01[:n], dirs01[:n], finite[:n], tgt[:n]
        use = torch.ones(n, dtype=torch.bool, device=self.device) if mask is None else wp.to_torch(mask)[:n] != 0
        ok = finite & torch.isfinite(tgt).all(1)
        self._nonfinite += (use & ~ok).sum()
        weight = (use & ok).to(tgt.dtype)
        tgt = torch.where(ok.unsqueeze(1), tgt, torch.zeros_like(tgt))  # 0 * NaN would be NaN
        loss = relative_l2(self.model(pos01, dirs01), tgt, weight)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        self.opt.step()
        self.sched.step()
        self.steps += 1
        return loss.detach()

    def warmup(self, records: tuple[HitFeatures, wp.array], steps: int | None = None) -> torch.Tensor:
        """Train on pre-render records (primary hits sampled over the curves, with their E):
        `steps` minibatches of `batch` records in a seeded random order (default: one pass).
        Returns the per-step losses as a device tensor."""
        feats, targets = records
        n = len(feats)
        steps = steps if steps is not None else max(1, -(-n // self.batch))
        gen = torch.Generator().manual_seed(self.seed + 1)
        order = torch.randperm(n, generator=gen).to(self.device)
        p, w, t, e = (vec3_view(a) for a in (feats.position, feats.direction, feats.tangent, targets))
        losses = []
        for k in range(steps):
            lo = (k * self.batch) % n
            sel = order[lo: lo + self.batch]
            sub = HitFeatures(*(wp.from_torch(x[sel].contiguous(), dtype=wp.vec3) for x in (p, w, t)))
            losses.append(self.step(sub, wp.from_torch(e[sel].contiguous(), dtype=wp.vec3)))
        return torch.stack(losses)

    @torch.no_grad()
    def infer(self, inputs: HitFeatures, out: wp.array, mask: wp.array | None = None) -> None:
        """Write sigma into `out` (wp.vec3, same length); records with mask 0 or non-finite
        inputs get 0, so the caller may add `out` to L' unconditionally."""
        pos01, dirs01, finite = self.encode_inputs(inputs)
        dst = vec3_view(out)
        keep = finite if mask is None else finite & (wp.to_torch(mask) != 0)
        for a in range(0, pos01.shape[0], INFER_CHUNK):
            b = a + INFER_CHUNK
            sig = self.model(pos01[a:b], dirs01[a:b])
            dst[a:b] = torch.where(keep[a:b].unsqueeze(1), sig, torch.zeros_like(sig))
