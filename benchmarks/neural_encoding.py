"""Hash-grid encoding: torch vs Warp kernels, forward and forward + backward, and a full
trainer step / inference per backend. Decides warp_hair.encoding.default_backend.

    python -m benchmarks.neural_encoding --device cpu --threads 1
    python -m benchmarks.neural_encoding --device cuda:0 --json out.json

Times are medians over --repeats after --warmup untimed runs, synchronised on the device.
No tqdm or Pillow needed. --selftest checks zero-copy and torch/Warp agreement on the device;
--driver W H SPP times render_hair_neural against a synthetic tracer (network share only).
Figures so far: warp_hair.encoding.default_backend's docstring.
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


def selftest(dev, torch) -> dict:
    """Zero-copy and backend agreement on this device (the GPU machine has no pytest)."""
    from warp_hair.encoding import HashGrid

    a = wp.zeros(64, dtype=wp.vec3, device=wp.device_from_torch(dev))
    t = wp.to_torch(a)
    u = torch.zeros(32, 3, device=dev)
    b = wp.from_torch(u, dtype=wp.vec3)
    shared = t.data_ptr() == a.ptr and b.ptr == u.data_ptr()
    g_t = HashGrid(backend="torch", generator=torch.Generator().manual_seed(0)).to(dev)
    g_w = HashGrid(backend="warp", generator=torch.Generator().manual_seed(0)).to(dev)
    with torch.no_grad():
        g_t.table.normal_()
        g_w.table.copy_(g_t.table)
    x = torch.rand(8192, 3, device=dev)
    up = torch.randn(8192, 32, device=dev)
    y_t, y_w = g_t(x), g_w(x)
    (y_t * up).sum().backward()
    (y_w * up).sum().backward()
    return {"zero_copy": bool(shared), "forward_max_abs_diff": float((y_t - y_w).detach().abs().max()),
            "grad_max_abs_diff": float((g_t.table.grad - g_w.table.grad).abs().max()),
            "grad_max_abs": float(g_t.table.grad.abs().max())}


def driver_run(dev, torch, width: int, height: int, spp: int) -> dict:
    """render_hair_neural against a synthetic tracer (torch-made arrays, zero-copy to Warp):
    the network side's share of a frame, with no path tracing in it."""
    from warp_hair.online import TraceBatch, render_hair_neural
    from warp_hair.trainer import HitFeatures, OnlineTrainer

    n = width * height
    pix = torch.arange(n, device=dev)
    uv = torch.stack([(pix % width + 0.5) / width, (pix // width + 0.5) / height], 1)
    pos = torch.cat([uv, torch.full((n, 1), 0.5, device=dev)], 1).contiguous()
    wo = torch.nn.functional.normalize(torch.cat([uv - 0.5, torch.ones(n, 1, device=dev)], 1), dim=1).contiguous()
    hair = ((uv - 0.5).square().sum(1) < 0.16).int().contiguous()
    e_field = (0.3 + 0.2 * torch.sin(6.0 * uv[:, :1])) * torch.tensor([1.0, 0.7, 0.4], device=dev)
    v3 = lambda x: wp.from_torch(x.contiguous(), dtype=wp.vec3)  # noqa: E731

    def trace(beta, pixels, seed, sample, count=1, slot=0):  # online.TraceFn (count 1 only)
        if pixels is None:
            return TraceBatch(v3(torch.full((n, 3), 0.2, device=dev)), HitFeatures(v3(pos), v3(wo), v3(wo)), wp.from_torch(hair))
        idx = wp.to_torch(pixels).long()
        f = HitFeatures(v3(pos[idx]), v3(wo[idx]), v3(wo[idx]))
        return TraceBatch(v3(torch.zeros(len(idx), 3, device=dev)), f, wp.from_torch(hair[idx].contiguous()), v3(e_field[idx]))

    tr = OnlineTrainer(((0, 0, 0), (1, 1, 1)), device=str(wp.device_from_torch(dev)), seed=0)
    img, stats = render_hair_neural(trace, tr, width, height, spp=spp, beta=5, profile=True)
    mask = hair.cpu().numpy().reshape(height, width) != 0
    err = abs(img[mask] - (0.2 + e_field.cpu().numpy().reshape(height, width, 3)[mask])).mean()
    return {"width": width, "height": height, "spp": spp, "train_records": stats["train_records"],
            "seconds": stats["seconds"], "stage_seconds": stats["stage_seconds"],
            "final_loss": stats["losses"][-1], "mean_abs_err_on_hair": float(err), "backend": stats["encoding_backend"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--batch", type=int, nargs="+", default=[16384, 262144])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    ap.add_argument("--json", default=None, help="also write the results here")
    ap.add_argument("--selftest", action="store_true", help="also check zero-copy and backend agreement")
    ap.add_argument("--driver", type=int, nargs=3, metavar=("W", "H", "SPP"), default=None,
                    help="also time render_hair_neural against a synthetic tracer")
    args = ap.parse_args()

    import torch

    from warp_hair.encoding import HashGrid
    from warp_hair.trainer import HitFeatures, OnlineTrainer

    torch.set_num_threads(args.threads)
    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    dev = torch.device(wp.device_to_torch(args.device))
    sync = (lambda: torch.cuda.synchronize(dev)) if dev.type == "cuda" else (lambda: None)
    gen = torch.Generator().manual_seed(0)
    rows = []
    checks = selftest(dev, torch) if args.selftest else None
    if checks:
        print("selftest", checks)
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
    drv = driver_run(dev, torch, *args.driver) if args.driver else None
    if drv:
        print("driver", drv)
    name = torch.cuda.get_device_name(dev) if dev.type == "cuda" else platform.processor() or platform.machine()
    result = {"date": datetime.date.today().isoformat(), "device": args.device, "device_name": name,
              "torch": torch.__version__, "warp": wp.__version__, "torch_threads": args.threads, "selftest": checks, "driver": drv, "rows": rows}
    for r in rows:
        per = r["seconds"] / r["batch"] * 1e9
        print(f"{r['what']:<26} {r['backend']:<6} n={r['batch']:>7}  {r['seconds'] * 1e3:9.3f} ms  {per:8.1f} ns/record")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
