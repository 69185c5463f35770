"""Registers, stack frame, static shared memory and SASS size of every kernel in precompiled
CUBINs, read from their ELF sections (.nv.info attributes), with no GPU and no CUDA toolkit:

    python -m benchmarks.gpu.kernel_resources .gpucache/cache/1.19.0/*/*.cubin

Registers and stack bound the warps an SM holds (65,536 registers per SM: 255 registers a
thread leave one 256-thread block), which warp_ltc/occupancy.py trades against spills.
"""

from __future__ import annotations

import argparse
import struct
from pathlib import Path

EIATTR = {0x2F: "registers", 0x11: "stack_bytes"}  # EIATTR_REGCOUNT, EIATTR_FRAME_SIZE


def _attributes(b: bytes, off: int, size: int):
    i = off
    while i < off + size:
        fmt, attr = b[i], b[i + 1]
        if fmt == 4:  # EIFMT_SVAL: a 16-bit length, then the value
            n, = struct.unpack_from("<H", b, i + 2)
            yield attr, b[i + 4:i + 4 + n]
            i += 4 + n
        else:
            i += 4 if fmt == 3 else 2


def kernel_resources(path: str) -> dict[str, dict]:
    b = Path(path).read_bytes()
    shoff, = struct.unpack_from("<Q", b, 0x28)
    entsize, count, names_index = struct.unpack_from("<HHH", b, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", b, shoff + i * entsize) for i in range(count)]
    strings = sections[names_index][4]
    name = lambda o: b[strings + o:b.index(b"\0", strings + o)].decode()  # noqa: E731
    symtab = next(s for s in sections if s[1] == 2)
    symstr = sections[symtab[6]][4]
    symbols = [b[symstr + o:b.index(b"\0", symstr + o)].decode()
               for o in (struct.unpack_from("<I", b, symtab[4] + j * 24)[0] for j in range(symtab[5] // 24))]
    out: dict[str, dict] = {}
    for s in sections:
        n = name(s[0])
        if n == ".nv.info":
            for attr, v in _attributes(b, s[4], s[5]):
                if attr in EIATTR and len(v) >= 8:
                    f, value = struct.unpack_from("<II", v)
                    out.setdefault(symbols[f], {})[EIATTR[attr]] = value
        elif n.startswith(".nv.shared."):
            out.setdefault(n[len(".nv.shared."):], {})["shared_bytes"] = s[5]
        elif n.startswith(".text."):
            out.setdefault(n[len(".text."):], {})["sass_bytes"] = s[5]
    return {k: v for k, v in out.items() if "sass_bytes" in v}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("cubins", nargs="+")
    args = ap.parse_args()
    for p in args.cubins:
        for kernel, r in sorted(kernel_resources(p).items()):
            if "backward" not in kernel:
                print(f"{Path(p).parent.name[:48]:48s} {kernel[:56]:56s} " + " ".join(f"{k} {v}" for k, v in r.items()))


if __name__ == "__main__":
    main()
