"""Converged references: high-spp path tracing per scene (hair-pt where the scene has
curves), cached under a content hash.

The key covers the scene's bytes (and the files it names beside it), the renderer's source
code, and the settings; any change regenerates the reference on the next run.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

import usd_scenes

CACHE = Path(__file__).parent / "cache"
PACKAGES = ("usd_scenes", "warp_ltc")  # the code a PT reference depends on


def code_version() -> str:
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for pkg in PACKAGES:
        for f in sorted((root / pkg).rglob("*.py")):
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def scene_digest(path: str) -> str:
    """The stage file plus every sibling asset (textures, sublayers) it could reference."""
    p = Path(path)
    h = hashlib.sha256(p.read_bytes())
    for sib in sorted(p.parent.glob("*")):
        if sib != p and sib.suffix.lower() in (".exr", ".usda", ".usdc", ".usd") and sib.name.encode() in p.read_bytes():
            h.update(sib.read_bytes())
    return h.hexdigest()[:16]


def baseline_method(scene) -> str:
    """The unbiased path tracer for a scene: hair-pt where there are curves, else pt."""
    return "hair-pt" if scene.curves else "pt"


def reference(path: str, resolution, spp: int, max_depth: int, device: str, seed: int = 12345) -> tuple[np.ndarray, dict]:
    """The cached reference image, rendered anew when its key is not in the cache."""
    from usd_scenes.film import read_exr, write_exr
    from usd_scenes.render import RenderOptions, render_with_stats

    settings = {"resolution": list(resolution), "spp": spp, "max_depth": max_depth, "seed": seed,
                "method": baseline_method(usd_scenes.load(path))}
    key = hashlib.sha256(json.dumps([scene_digest(path), code_version(), settings], sort_keys=True).encode()).hexdigest()[:20]
    exr, meta = CACHE / f"{Path(path).stem}-{key}.exr", CACHE / f"{Path(path).stem}-{key}.json"
    if exr.exists() and meta.exists():
        return read_exr(exr), json.loads(meta.read_text())
    opts = RenderOptions(spp=spp, max_depth=max_depth, device=device, resolution=tuple(resolution), seed=seed)
    img, stats = render_with_stats(path, baseline_method(usd_scenes.load(path)), opts)
    CACHE.mkdir(exist_ok=True)
    write_exr(exr, img)
    info = {"key": key, "scene": path, "settings": settings, "device": stats["device"],
            "seconds": stats["stages"]["path_trace"], "code_version": code_version()}
    meta.write_text(json.dumps(info, indent=2))
    return img, info
