"""Hash-grid encoding: torch vs Warp kernels, forward and forward + backward, and a full
trainer step / inference per backend. Decides warp_hair.encoding.default_backend.

    python -m benchmarks.neural_encoding --device cpu --threads 1
    python -m benchmarks.neural_encoding --device cuda:0 --json out.json

Times are medians over --repeats after --warmup untimed runs, synchronised on the device.
No tqdm or Pillow needed. Results measured so far are in the report of issue 8 / RESULTS.md.
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import statistics
import time

import warp as wp


def _timed(fn, sync, warmup: int, repeats: int) -> float:
    for _ in range(warmup):
        fn()
    sync()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        sync()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--batch", type=int, nargs="+", default=[16384, 262144])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    ap.add_argument("--json", default=None, help="also write the results here")
    args = ap.parse_args()

    import torch

    from warp_hair.encoding import HashGrid
    from warp_hair.trainer import HitFeatures, OnlineTrainer

    torch.set_num_threads(args.threads)
    wp.config.quiet = True
    wp.init()
    dev = torch.device(wp.device_to_torch(args.device))
    sync = (lambda: torch.cuda.synchronize(dev)) if dev.type == "cuda" else (lambda: None)
    gen = torch.Generator().manual_seed(0)
    rows = []
    for n in args.batch:
        x = torch.rand(n, 3, generator=gen).to(dev)
        grids = {b: HashGrid(backend=b, generator=torch.Generator().manual_seed(1)).to(dev) for b in ("torch", "warp")}
        ref = grids["torch"](x)
        err = float((grids["warp"](x) - ref).detach().abs().max())
        for b, g in grids.items():
            def fwd(g=g):
                with torch.no_grad():
                    g(x)

            def fwd_bwd(g=g):
                g.table.grad = None
                g(x).sum().backward()

            rows.append({"what": "hashgrid forward", "backend": b, "batch": n, "seconds": _timed(fwd, sync, args.warmup, args.repeats)})
            rows.append({"what": "hashgrid forward+backward", "backend": b, "batch": n,
                         "seconds": _timed(fwd_bwd, sync, args.warmup, args.repeats), "max_abs_diff_vs_torch": err})
        wd = wp.device_from_torch(dev)
        rnd = lambda: wp.from_torch(torch.rand(n, 3, generator=gen).to(dev) * 2 - 1, dtype=wp.vec3)  # noqa: E731
        feats = HitFeatures(rnd(), rnd(), rnd())
        targets = wp.from_torch(torch.rand(n, 3, generator=gen).to(dev), dtype=wp.vec3)
        out = wp.empty(n, dtype=wp.vec3, device=wd)
        for b in ("torch", "warp"):
            tr = OnlineTrainer(((-1, -1, -1), (1, 1, 1)), device=args.device, seed=0, batch=n, backend=b)
            rows.append({"what": "trainer step", "backend": b, "batch": n,
                         "seconds": _timed(lambda: tr.step(feats, targets), sync, args.warmup, args.repeats)})
            rows.append({"what": "trainer infer", "backend": b, "batch": n,
                         "seconds": _timed(lambda: tr.infer(feats, out), sync, args.warmup, args.repeats)})
    name = torch.cuda.get_device_name(dev) if dev.type == "cuda" else platform.processor() or platform.machine()
    result = {"date": datetime.date.today().isoformat(), "device": args.device, "device_name": name,
              "torch": torch.__version__, "warp": wp.__version__, "torch_threads": args.threads, "rows": rows}
    for r in rows:
        per = r["seconds"] / r["batch"] * 1e9
        print(f"{r['what']:<26} {r['backend']:<6} n={r['batch']:>7}  {r['seconds'] * 1e3:9.3f} ms  {per:8.1f} ns/record")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
