"""Neural high-order hair radiance (issue 8, KT et al. 2023): the public entry points.

    encoding.py  hash grid (torch and Warp backends) + one-blob; inputs remapped to [0, 1]
    hashgrid.py  grid layout and the Warp kernels (no torch)
    mlp.py       sigma: 56 -> 64 -> 64 -> 3, softplus; relative L2 loss
    trainer.py   OnlineTrainer: step / warmup / infer on Warp arrays, zero-copy via torch
    online.py    render_hair_neural(trace_fn, ...): the per-iteration loop and its contract

Importing this module imports torch; only the hair-neural method should import it.
"""

from .hashgrid import GridLayout
from .mlp import RadianceMLP, relative_l2
from .online import TRAIN_FRACTION, TraceBatch, TraceFn, render_hair_neural, training_count
from .trainer import HitFeatures, OnlineTrainer

__all__ = [
    "GridLayout", "HitFeatures", "OnlineTrainer", "RadianceMLP", "TRAIN_FRACTION", "TraceBatch", "TraceFn",
    "relative_l2", "render_hair_neural", "training_count",
]
