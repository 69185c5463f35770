"""Image error metrics as DESIGN.md defines them, plus HDR-FLIP where flip-evaluator is installed."""

from __future__ import annotations

import numpy as np


def mse(x: np.ndarray, ref: np.ndarray) -> float:
    return float(np.mean((np.asarray(x, np.float64) - ref) ** 2))


def rel_mse(x: np.ndarray, ref: np.ndarray) -> float:
    """mean((x - ref)^2 / (ref^2 + 1e-2)), averaged over pixels and channels."""
    r = np.asarray(ref, np.float64)
    return float(np.mean((np.asarray(x, np.float64) - r) ** 2 / (r * r + 1e-2)))


def bias(x: np.ndarray, ref: np.ndarray) -> float:
    """|mean(x - ref)| / mean(ref)."""
    r = np.asarray(ref, np.float64)
    return float(abs(np.mean(np.asarray(x, np.float64) - r)) / max(np.mean(r), 1e-30))


def flip(x: np.ndarray, ref: np.ndarray) -> float | None:
    """Mean HDR-FLIP (NVIDIA's flip-evaluator), or None when that package is absent."""
    try:
        import flip_evaluator
    except ImportError:
        return None
    _, mean, _ = flip_evaluator.evaluate(np.maximum(ref, 0).astype(np.float32), np.maximum(x, 0).astype(np.float32),
                                         "HDR", applyMagma=False)
    return float(mean)


def all_errors(x: np.ndarray, ref: np.ndarray) -> dict:
    out = {"mse": mse(x, ref), "relmse": rel_mse(x, ref), "bias": bias(x, ref)}
    f = flip(x, ref)
    if f is not None:
        out["flip"] = f
    return out
