"""Peer renderers the benchmarks compare against. Optional: nothing here is a core dependency.

`pip install warp-pbr[peers]` installs Mitsuba 3. Its LLVM (CPU) variants need a shared
libLLVM >= 16 (drjit 1.5 emits `fminimum`, which LLVM 15 cannot select); point
DRJIT_LIBLLVM_PATH at it, e.g. Debian's libllvm19: /usr/lib/x86_64-linux-gnu/libLLVM.so.19.1.
"""

from __future__ import annotations

import glob
import os

# Where Debian/Ubuntu put libLLVM; the newest match wins.
_LLVM_GLOBS = ("/usr/lib/x86_64-linux-gnu/libLLVM.so.*", "/usr/lib/x86_64-linux-gnu/libLLVM-*.so.1",
               "/usr/lib/llvm-*/lib/libLLVM*.so*")


def _llvm_version(path: str) -> int:
    digits = "".join(c if c.isdigit() else " " for c in os.path.basename(path)).split()
    return int(digits[0]) if digits else 0


def find_libllvm() -> str | None:
    """DRJIT_LIBLLVM_PATH if set, else the newest libLLVM >= 16 on the system."""
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        return os.environ["DRJIT_LIBLLVM_PATH"]
    found = sorted({p for g in _LLVM_GLOBS for p in glob.glob(g)}, key=_llvm_version)
    found = [p for p in found if _llvm_version(p) >= 16]
    return found[-1] if found else None


def import_mitsuba(variant: str | None = None):
    """mitsuba with a JIT variant set, or ImportError saying why.

    `variant`, else $WARP_PBR_MITSUBA_VARIANT, else llvm_ad_rgb. Scalar variants are refused:
    the converter hands whole numpy arrays to mi.Float, which only the JIT variants accept.
    """
    lib = find_libllvm()
    if lib:
        os.environ.setdefault("DRJIT_LIBLLVM_PATH", lib)
    import mitsuba as mi  # ImportError when the `peers` extra is not installed

    v = variant or os.environ.get("WARP_PBR_MITSUBA_VARIANT", "llvm_ad_rgb")
    if not v.startswith(("llvm_", "cuda_")):
        raise ImportError(f"mitsuba variant {v!r}: the peer needs a JIT variant (llvm_ad_rgb or cuda_ad_rgb)")
    try:
        mi.set_variant(v)
    except Exception as e:  # a variant fails when its JIT backend (libLLVM, CUDA) is missing
        hint = "" if lib or v.startswith("cuda_") else " (no libLLVM >= 16 found: install libllvm19 or set DRJIT_LIBLLVM_PATH)"
        raise ImportError(f"mitsuba variant {v!r} unusable: {e}{hint}") from e
    return mi
