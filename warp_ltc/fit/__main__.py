"""`python -m warp_ltc.fit iso|aniso [--device D] [--seed S] ...`: fit and write a table."""

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from . import FIT_VERSION, grid

DATA = Path(__file__).resolve().parents[1] / "data"
PARAM = {
    "iso": "Heitz 2016: [t, r], sqrt(1 - cos theta_v) = t/63, roughness = r/63, alpha = "
           "max(roughness^2, 1e-4), cos theta_v >= 1e-3. minv = (a, b, c, d) of "
           "Minv = [[a, 0, b], [0, 1, 0], [c, 0, d]], view in the xz-plane towards +x.",
    "aniso": "[i, j, k, l]: alpha_x = max((i/7)^(1/alpha_power), 1e-4) (alpha_power 0.5: roughness axis), lambda = "
             "j/7, alpha_y = max(alpha_x lambda^(1/lambda_power), 1e-4) (lambda_power 0.5: lambda^2), sqrt(1 - cos theta_v) = k/7 "
             "(cos >= 1e-3), phi_v = l/7 pi/2, alpha_x along +x. m: forward LTC matrix, in the local frame "
             "(blend 'local': blended as stored) or the view frame (blend 'view': local M = R(phi_v) m "
             "R(-phi_v), the k = 0 row local), refitted jointly through the quadrilinear lookup "
             "(warp_ltc.fit.refine); stage1_minv: the per-node fits (aligned local Minv, unit "
             "Frobenius norm).",
}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m warp_ltc.fit", description=__doc__)
    ap.add_argument("table", choices=["iso", "aniso"])
    ap.add_argument("--device", default="cpu", help="torch/Warp device: cpu or cuda[:N]")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--iters", type=int, default=None,
                    help="iso: 300; aniso stage 1: 6000 on CUDA, 400 on the CPU (the shipped table: 6000 on an H100)")
    ap.add_argument("--samples", type=int, default=None,
                    help="lobe samples per cell, rounded to a square (iso: 1024; aniso stage 1: 1024 on CUDA, 576 on the CPU)")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--stage1", type=Path, default=None,
                    help="aniso: reuse the per-node fits (stage1_minv, or minv of a table "
                         "written before stage 2 existed) of this .npz and run stage 2 only")
    ap.add_argument("--alpha-power", type=float, default=None,
                    help=f"aniso: the alpha_x axis, alpha_x^p = i/7 (default {grid.ANISO_POWER}; 0.5: roughness)")
    ap.add_argument("--lambda-power", type=float, default=None,
                    help=f"aniso: the ratio axis, (alpha_y/alpha_x)^q = j/7 (default {grid.LAMBDA_POWER}; 1: linear)")
    ap.add_argument("--fresh-samples", action=argparse.BooleanOptionalAction, default=True,
                    help="aniso stage 1: new lobe and cosine samples every iteration (v1.4: one fixed set)")
    ap.add_argument("--directions", type=int, default=None,
                    help="aniso stage 1: SW projection directions per iteration (64 on CUDA, 8 on the CPU)")
    ap.add_argument("--sw-power", type=int, choices=[1, 2], default=1,
                    help="aniso stage 1: the SW loss, 1 (W1, KT 2022's L1) or 2 (squared W2, as v1.4)")
    ap.add_argument("--polish-iters", type=int, default=0,
                    help="aniso stage 1: triangular-discrimination polish steps (v1.4: 300; it hurts fresh-sample fits)")
    ap.add_argument("--blend", choices=["view", "local"], default="local",
                    help="aniso: store and blend M in the local frame (as KT 2022) or the view frame (as v1.4)")
    ap.add_argument("--iso-slice", action=argparse.BooleanOptionalAction, default=True,
                    help="aniso: take the lambda = 1 nodes from our iso table (ltc_iso.npz) instead of fitting them")
    ap.add_argument("--refine-iters", type=int, default=None, help="aniso stage 2: Adam steps (default 100; v1.4: 400)")
    ap.add_argument("--refine-lr", type=float, default=None, help="aniso stage 2: Adam learning rate (default 2e-3; v1.4: 1e-2)")
    ap.add_argument("--refine-loss", choices=["count_sqrt_over", "sqrt_over"], default=None,
                    help="aniso stage 2: per-light loss (polygon_torch.irradiance_error; v1.4: sqrt_over)")
    ap.add_argument("--refine-tail-weight", type=float, default=None,
                    help="aniso stage 2: weight of count_sqrt_over's sqrt_over part (default 1)")
    ap.add_argument("--targets-cache", type=Path, default=None,
                    help="aniso stage 2: read the training lights' integrals from this .npz, or write them there")
    ap.add_argument("--lights-beside", action=argparse.BooleanOptionalAction, default=None,
                    help="aniso: compute stage 2's training lights in a child process during stage 1 (default: on CUDA)")
    ap.add_argument("--stage1-only", action="store_true",
                    help="aniso: stop after stage 1 and write its per-node fits to --out (for a later --stage1)")
    args = ap.parse_args(argv)
    if args.stage1_only and (args.table != "aniso" or args.out is None or args.stage1 is not None):
        ap.error("--stage1-only needs the aniso table, an --out file and no --stage1")
    if args.alpha_power is not None:
        if not 0.0 < args.alpha_power <= 1.0:
            ap.error(f"--alpha-power must be in (0, 1], got {args.alpha_power}")
        grid.ANISO_POWER = args.alpha_power  # read by every grid function at call time
    if args.lambda_power is not None:
        if not 0.0 < args.lambda_power <= 1.0:
            ap.error(f"--lambda-power must be in (0, 1], got {args.lambda_power}")
        grid.LAMBDA_POWER = args.lambda_power

    import torch
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    torch.manual_seed(args.seed)
    start = time.perf_counter()
    if args.table == "iso":
        from .isotropic import fit_table
        side = int(round(np.sqrt(args.samples or 1024)))
        tab = fit_table(side=side, iters=args.iters or 300, seed=args.seed, device=args.device)
    else:
        from .anisotropic import fit_table
        stage1, stage1_run = None, None
        if args.stage1 is not None:
            with np.load(args.stage1) as f:
                key = "stage1_minv" if "stage1_minv" in f.files else "minv"
                stage1 = (f[key].astype(np.float64), f["objective"].astype(np.float64))
                stage1_run = json.loads(str(f["meta"])) if "meta" in f.files else None
            for name, now in (("alpha_power", grid.ANISO_POWER), ("lambda_power", grid.LAMBDA_POWER)):
                was = (stage1_run or {}).get(name, 0.5)  # files without metadata predate the axes' choice
                if float(was) != now:
                    ap.error(f"--stage1 {args.stage1}: its {name} is {was}, this fit's {now}")
        from .refine import REFINE_ITERS
        gpu = args.device.startswith("cuda")  # stage 1's size: the shipped fit on an H100, or what a CPU does in ~15 min
        tab = fit_table(samples=args.samples or (1024 if gpu else 576), iters=args.iters or (6000 if gpu else 400),
                        seed=args.seed, device=args.device, stage1=stage1, fresh=args.fresh_samples,
                        n_dirs=args.directions or (64 if gpu else 8), polish_iters=args.polish_iters,
                        stage1_only=args.stage1_only, sw_power=args.sw_power, blend=args.blend,
                        from_iso=args.iso_slice, refine_iters=args.refine_iters or REFINE_ITERS,
                        refine_lr=args.refine_lr, refine_loss=args.refine_loss,
                        refine_tail_weight=args.refine_tail_weight, targets_cache=args.targets_cache,
                        lights_beside=args.lights_beside)
    seconds = time.perf_counter() - start
    meta = {"table": args.table, "parameterisation": PARAM[args.table], "code_version": FIT_VERSION,
            "seed": args.seed, "device": args.device, "fit_seconds": round(seconds, 1),
            "cpu_count": os.cpu_count(), "load_average_1min": os.getloadavg()[0],
            "machine": platform.processor() or platform.machine(),
            "date": time.strftime("%Y-%m-%d %H:%M"), "settings": tab.pop("settings"),
            "grid_alpha_min": grid.ALPHA_MIN, "grid_cos_min": grid.COS_MIN}
    if args.device.startswith("cuda"):
        meta["gpu"] = torch.cuda.get_device_name(torch.device(args.device))
    if args.table == "aniso":
        meta["alpha_power"] = grid.ANISO_POWER
        meta["lambda_power"] = grid.LAMBDA_POWER
        meta["blend"] = args.blend
        if stage1_run is not None:  # where and how stage 1 ran, when another run did it
            meta["stage1_run"] = {k: stage1_run.get(k) for k in ("device", "gpu", "fit_seconds", "date", "machine",
                                                                 "code_version", "seed", "settings")}
    out = args.out or DATA / f"ltc_{args.table}.npz"
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, meta=np.array(json.dumps(meta)), **tab)
    print(f"wrote {out} in {seconds:.1f} s (load average {meta['load_average_1min']:.2f})")


if __name__ == "__main__":
    main()
