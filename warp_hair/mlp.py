"""The radiance network sigma(x1, omega, t1) ~ E and its loss (torch).

Network: encoding (56) -> 64 -> ReLU -> 64 -> ReLU -> 3 -> softplus. Softplus keeps the
prediction non-negative (E is radiance) without exp's failure modes at lr 1e-2: exp overflows
after one large step and its gradient grows with the output; softplus is linear for large
values and smooth near zero.

`output="linear"` drops the softplus while training and clamps at 0 only at inference. Where
E is sparse (beta >= 5 on dense hair: most records 0, a few large) the softplus can saturate:
its pre-activation is pushed far below 0, where its gradient vanishes, and does not come back,
so the prediction stays ~0 and E is lost (hair_dense,
beta 13, CPU: sigma 1e-9, image 2.9 % dark; linear: 0.07 %). At beta 1 the linear output was
noisier there (relMSE 1.37e-2 against 1.12e-2, 3 seeds, 32 x 32), so softplus stays at beta 1
(warp_hair.methods.default_sigma_output).

Loss, our reading of "relative L2 on luminance" (as in Neural Radiance Caching): the squared
error of all three channels, normalised by the squared luminance of the prediction, which is
detached so the normaliser is a per-record weight and not something the network can grow to
shrink the loss:
    loss = mean over valid records and channels of (pred_c - target_c)^2 / (lum(pred)^2 + 0.01)
A loss on luminance alone would leave the chroma of E unconstrained. The 0.01 (radiance^2)
keeps near-black records from dominating; it matches the benchmark relMSE's 1e-2.
Luminance is Rec. 709: 0.2126 R + 0.7152 G + 0.0722 B.
"""

from __future__ import annotations

import torch

from .encoding import HitEncoding
from .hashgrid import GridLayout

LUMA = (0.2126, 0.7152, 0.0722)
REL_EPS = 0.01
HIDDEN = 64
OUTPUTS = ("softplus", "linear")


def luminance(rgb: torch.Tensor) -> torch.Tensor:
    return rgb @ torch.tensor(LUMA, device=rgb.device, dtype=rgb.dtype)


def relative_l2(pred: torch.Tensor, target: torch.Tensor, weight: torch.Tensor | None = None) -> torch.Tensor:
    """Weighted mean of the per-record loss above; weight 0 drops a record exactly."""
    per = ((pred - target) ** 2).mean(-1) / (luminance(pred).detach() ** 2 + REL_EPS)
    if weight is None:
        return per.mean()
    return (per * weight).sum() / weight.sum().clamp_min(1.0)


class RadianceMLP(torch.nn.Module):
    def __init__(self, layout: GridLayout = GridLayout(), backend: str = "torch", seed: int = 0,
                 output: str = "softplus"):
        super().__init__()
        if output not in OUTPUTS:
            raise ValueError(f"sigma output {output!r}: expected one of {', '.join(OUTPUTS)}")
        self.output = output
        # All parameters come from one CPU generator seeded here, so the same seed gives the same
        # initial weights on every device (the module is moved to its device afterwards).
        gen = torch.Generator().manual_seed(seed)
        self.encoding = HitEncoding(layout, backend, gen)
        dims = [self.encoding.out_dim, HIDDEN, HIDDEN, 3]
        layers: list[torch.nn.Module] = []
        for i, (a, b) in enumerate(zip(dims[:-1], dims[1:])):
            lin = torch.nn.Linear(a, b)
            bound = (6.0 / a) ** 0.5 if i < len(dims) - 2 else (1.0 / a) ** 0.5  # He for ReLU layers
            with torch.no_grad():
                lin.weight.uniform_(-bound, bound, generator=gen)
                lin.bias.zero_()
            layers += [lin, torch.nn.ReLU()]
        self.mlp = torch.nn.Sequential(*layers[:-1])

    def forward(self, pos01: torch.Tensor, dirs01: torch.Tensor) -> torch.Tensor:
        x = self.mlp(self.encoding(pos01, dirs01))
        if self.output == "softplus":
            return torch.nn.functional.softplus(x)
        return x if torch.is_grad_enabled() else x.clamp_min(0.0)  # linear: clamped when inferring
