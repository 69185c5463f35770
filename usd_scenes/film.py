"""Images out: linear float32 RGB OpenEXR, and an sRGB PNG preview (Pillow).

Row 0 is the top of the image. Non-finite pixels never reach a file: `write_exr` refuses them,
because the renderers already drop non-finite samples and count them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def read_exr(path: str | Path) -> np.ndarray:
    """(H, W, 3) float32 from an RGB (or R, G, B) EXR."""
    import OpenEXR

    with OpenEXR.File(str(path)) as f:
        ch = f.channels()
        if "RGB" in ch:
            return np.asarray(ch["RGB"].pixels, np.float32)
        if "RGBA" in ch:
            return np.asarray(ch["RGBA"].pixels, np.float32)[..., :3]
        if all(c in ch for c in "RGB"):
            return np.stack([np.asarray(ch[c].pixels, np.float32) for c in "RGB"], -1)
        if "Y" in ch:
            return np.repeat(np.asarray(ch["Y"].pixels, np.float32)[..., None], 3, -1)
    raise ValueError(f"{path}: no RGB, RGBA, R/G/B or Y channels in {sorted(ch)}")


def write_exr(path: str | Path, img: np.ndarray) -> None:
    import OpenEXR

    img = np.ascontiguousarray(img, dtype=np.float32)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"{path}: expected an (H, W, 3) image, got shape {img.shape}")
    if not np.isfinite(img).all():
        raise ValueError(f"{path}: image has {int((~np.isfinite(img)).sum())} non-finite values")
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": img}) as f:
        f.write(str(path))


def to_srgb8(img: np.ndarray, exposure: float = 0.0) -> np.ndarray:
    """Clamped tone map: scale by 2^exposure, clamp to [0, 1], sRGB-encode, quantise."""
    x = np.clip(np.nan_to_num(img * (2.0**exposure), nan=0.0), 0.0, 1.0)
    srgb = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)
    return (srgb * 255.0 + 0.5).astype(np.uint8)


def write_png(path: str | Path, img: np.ndarray, exposure: float = 0.0) -> None:
    from PIL import Image

    Image.fromarray(to_srgb8(img, exposure), "RGB").save(str(path))
