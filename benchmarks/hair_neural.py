"""hair-neural against hair-pt and the NRC baseline: time against error on the bundled hair
scenes (sparse brown: hair_small straight, hair_curly; dense blond, 50k strands grown at load
time: hair_dense straight, hair_dense_curly), relMSE / MSE / bias against a converged hair-pt
reference cached in benchmarks/cache (a .npy keyed by scene bytes, hair-pt code and
settings, as benchmarks/references.py keys the PT references).

  curves     time (warm-up + frames; compile, BVH and upload excluded) and errors per spp for
             hair-pt, hair-neural at beta = 1, 5, 13 and hair-nrc at beta = 1
  speedup    hair-neural's equal-error speed-up over hair-pt (hair-pt time to reach the same
             relMSE, log-log interpolated, slope -1 outside the measured range)
  bias       relMSE floor of each learned method at its largest spp against hair-pt's noise
             at 1024 spp (relMSE of the curve extrapolated with slope -1)
  breakdown  path tracing / training / inference shares of frame time (one profiled run)

Needs torch (CUDA build on a GPU), numpy and warp only: no tqdm, Pillow or OpenEXR.

    python -m benchmarks.hair_neural --device cuda:0
    python -m benchmarks.hair_neural --device cpu --resolution 24 24 --ref-spp 256 --pt-spp 4 16 64 \\
        --neural-spp 8 32 --reps 1 --batch 1024 --warmup-records 4096 --train-fraction 0.25
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

import numpy as np
import warp as wp

import usd_scenes
from usd_scenes.device import upload
from usd_scenes.render import RenderOptions, render_with_stats

from .common import median_time, provenance, save
from .hair_pt import hair_scene, with_melanin
from .metrics import bias, mse, rel_mse
from .references import CACHE, scene_digest
from .report import pt_time_for

ROOT = Path(__file__).resolve().parent.parent
HAIR_PT_CODE = ["usd_scenes", "warp_ltc", *(f"warp_hair/{m}.py" for m in
                ("bsdf", "curves", "pathtrace", "hair_device", "lobes", "tessellate", "methods", "generate"))]


def code_version() -> str:
    h = hashlib.sha256()
    for item in HAIR_PT_CODE:
        p = ROOT / item
        for f in sorted(p.rglob("*.py")) if p.is_dir() else [p]:
            h.update(f.relative_to(ROOT).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def reference(path: str, scene, resolution, spp: int, device: str, seed: int = 12345, variant: dict | None = None,
              dscene=None) -> tuple[np.ndarray, dict]:
    settings = {"method": "hair-pt", "resolution": list(resolution), "spp": spp, "seed": seed, **(variant or {})}
    key = hashlib.sha256(json.dumps([scene_digest(path), code_version(), settings], sort_keys=True).encode()).hexdigest()[:20]
    npy, meta = CACHE / f"{Path(path).stem}-hairpt-{key}.npy", CACHE / f"{Path(path).stem}-hairpt-{key}.json"
    if npy.exists() and meta.exists():
        return np.load(npy), json.loads(meta.read_text())
    img, st = render_with_stats(scene, "hair-pt", RenderOptions(spp=spp, seed=seed, device=device,
                                                                resolution=tuple(resolution), beta=100), dscene)
    CACHE.mkdir(exist_ok=True)
    np.save(npy, img)
    info = {"key": key, "scene": path, "settings": settings, "device": st["device"],
            "seconds": st["stages"]["path_trace"], "code_version": code_version()}
    meta.write_text(json.dumps(info, indent=2))
    return img, info


def run(scene, method: str, spp: int, beta: int, device: str, res, extra: dict, reps: int, ref: np.ndarray,
        dscene=None) -> dict:
    """Median time of `reps` renders (same seed) and the errors of the last image; dscene: the
    scene's upload, reused (its curve BVH is built once)."""
    out = {}

    def once():
        img, st = render_with_stats(scene, method, RenderOptions(spp=spp, seed=0, device=device, resolution=tuple(res),
                                                                 beta=beta, extra={**extra, "profile": False}), dscene)
        out.update(img=img, st=st)
        if method == "hair-pt":
            return st["stages"]["path_trace"]
        if method.startswith("mitsuba"):
            return st["stages"]["render"]
        return st["stages"]["warmup"] + st["stages"]["frames"]

    if method.startswith("mitsuba") and not extra.get("isolate"):
        once()  # Dr.Jit compiles its kernels for this budget on the first render: not timed (isolated: done there)
    med, times = median_time(once, reps)
    img, st = out["img"], out["st"]
    row = {"method": method, "beta": beta, "spp": spp, "seconds": med, "times": times,
           "relmse": rel_mse(img, ref), "mse": mse(img, ref), "bias": bias(img, ref)}
    if method.startswith("mitsuba"):
        row.update(variant=st.get("variant"), own_process=bool(st.get("isolated")))
    elif method != "hair-pt":
        row.update(warmup_seconds=st["stages"]["warmup"], nonfinite_targets=st["nonfinite_targets"],
                   train_records=st["train_records"], final_loss=st["losses"][-1] if st["losses"] else None)
    print_row(row, extra.get("samples_per_iteration"))  # as it lands: a run cut short still logs its rows
    return row


def print_row(r: dict, spi=None) -> None:
    print(f"  {r['method']:11s} beta {r['beta']:3d} spi {spi or '-'!s:>2} spp {r['spp']:5d}: "
          f"{r['seconds'] * 1e3:9.1f} ms  relMSE {r['relmse']:.3e}  bias {r['bias']:.2e}", flush=True)


def speedups(rows: list) -> list:
    pt = [{**r, "method": "pt"} for r in rows if r["method"] == "hair-pt"]
    out = []
    for r in rows:
        if r["method"] == "hair-pt":
            continue
        t_pt = pt_time_for(pt, max(r["relmse"], 1e-30))
        out.append({"method": r["method"], "beta": r["beta"], "spi": r.get("spi", 1), "spp": r["spp"], "seconds": r["seconds"],
                    "relmse": r["relmse"], "hair_pt_seconds_equal_error": t_pt, "speedup": t_pt / r["seconds"]})
    return out


def peer_speedups(rows: list, peer: str = "mitsuba-path") -> list:
    """hair-neural against a peer at equal error: the peer's time to reach each hair-neural row's
    relMSE, interpolated on the peer's measured curve only (no extrapolation: a peer curve that
    flattens on its own bias may never get there; then the speed-up is a lower bound, '>')."""
    pc = sorted((r["relmse"], r["seconds"]) for r in rows if r["method"] == peer)
    out = []
    if len(pc) < 2:
        return out
    le, lt = np.log([e for e, _ in pc]), np.log([t for _, t in pc])
    for r in rows:
        if r["method"] != "hair-neural":
            continue
        y = np.log(max(r["relmse"], 1e-30))
        if y < le[0]:  # below the peer's best error: it would need more than its largest budget
            t, bound = float(np.exp(lt[0])), ">"
        elif y > le[-1]:  # above the peer's worst error: its smallest budget already gets there
            t, bound = float(np.exp(lt[-1])), "<"
        else:
            t, bound = float(np.exp(np.interp(y, le, lt))), "="
        out.append({"peer": peer, "beta": r["beta"], "spi": r.get("spi", 1), "spp": r["spp"], "seconds": r["seconds"],
                    "relmse": r["relmse"], "peer_seconds_equal_error": t, "speedup": t / r["seconds"], "bound": bound})
    return out


def plot(name: str, rows: list, device: str) -> Path | None:
    """Time-vs-relMSE curves per method (log-log); skipped where matplotlib is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    fig, ax = plt.subplots(figsize=(6, 4))
    for key in sorted({(r["method"], r["beta"], r.get("spi", 1)) for r in rows}):
        pts = sorted((r["seconds"], r["relmse"]) for r in rows if (r["method"], r["beta"], r.get("spi", 1)) == key)
        label = key[0] if key[0] == "hair-pt" else f"{key[0]} beta={key[1]}" + (f" spi={key[2]}" if key[2] != 1 else "")
        ax.loglog(*zip(*pts), "o-", label=label)
    ax.set(xlabel="time (s)", ylabel="relMSE vs converged hair-pt", title=f"{name} ({device})")
    ax.legend(fontsize=8)
    out = Path(__file__).parent / "plots" / f"hair_neural_{name}_{device.replace(':', '')}.png"
    out.parent.mkdir(exist_ok=True)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--device", default=None)
    ap.add_argument("--scenes", nargs="+", default=["hair_small", "hair_curly", "hair_dense", "hair_dense_curly"])
    ap.add_argument("--resolution", type=int, nargs=2, default=(512, 512))
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--pt-spp", type=int, nargs="+", default=[4, 16, 64, 256])
    ap.add_argument("--neural-spp", type=int, nargs="+", default=[4, 16, 64])
    ap.add_argument("--betas", type=int, nargs="+", default=[1, 5, 13])
    ap.add_argument("--nrc-betas", type=int, nargs="*", default=[1], help="none: no NRC baseline")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--batch", type=int, default=16384)
    ap.add_argument("--warmup-records", type=int, default=None, help="default: 4 batches")
    ap.add_argument("--train-fraction", type=float, default=0.016)
    ap.add_argument("--melanin", type=float, nargs=2, metavar=("EU", "PHEO"), default=None,
                    help="override every hair material's melanin (e.g. 0.05 0.05: blond); scenes get a _blond-style suffix")
    ap.add_argument("--strands", type=int, default=None,
                    help="N procedural strands on the head in place of the scene's hair (straight for hair_small, "
                         "curly for hair_curly): dense hair, where deep paths matter")
    ap.add_argument("--samples-per-iteration", type=int, nargs="+", default=[1],
                    help="hair-neural / hair-nrc samples per pixel between training steps (each value is a curve)")
    ap.add_argument("--peer-spp", type=int, nargs="*", default=[],
                    help="also render Mitsuba 3's path tracer (mitsuba-path, same depth) at these spp, and "
                         "hair-neural's equal-error speed-up over it (needs the peers extra)")
    ap.add_argument("--sigma-output", choices=("softplus", "linear"), default=None,
                    help="the network's last activation (default: by beta, warp_hair.methods.default_sigma_output)")
    ap.add_argument("--peer-process", choices=("own", "shared"), default="own",
                    help="Mitsuba in a process of its own per render (default; Dr.Jit aborted beside ours on dense hair) or in this one")
    ap.add_argument("--side-stream", choices=("on", "off"), default="on",
                    help="off: training paths on the main CUDA stream, after the short paths (for comparison)")
    ap.add_argument("--train-ahead", type=int, default=None,
                    help="iterations by which the training paths lead their step (default warp_hair.online.TRAIN_AHEAD; "
                         "0 is the side stream beside the short paths only)")
    ap.add_argument("--tag", default="", help="appended to the record's name (several runs of one scene in one call)")
    args = ap.parse_args()
    styles = {"hair_small": "straight", "hair_curly": "curly"}
    if args.strands is not None and not set(args.scenes) <= set(styles):
        raise SystemExit(f"benchmarks.hair_neural: --strands regrows hair_small (straight) or hair_curly (curly); "
                         f"got {' '.join(args.scenes)}")
    device = str(wp.get_device(args.device))
    if args.peer_spp:
        from .peers import methods as peer_methods

        if peer_methods.mi is None:
            raise SystemExit("benchmarks.hair_neural: --peer-spp needs Mitsuba 3 (pip install -e '.[peers]')")
    res = args.resolution
    extra = {"batch": args.batch, "train_fraction": args.train_fraction, "side_stream": args.side_stream == "on",
             "sigma_output": args.sigma_output}
    if args.train_ahead is not None:
        extra["train_ahead"] = args.train_ahead
    if args.warmup_records is not None:
        extra["warmup_records"] = args.warmup_records
    rec = {**provenance(device), "resolution": list(res), "ref_spp": args.ref_spp, "extra": extra, "melanin": args.melanin,
           "strands": args.strands, "scenes": {}}
    try:
        import torch

        rec["torch"] = torch.__version__
    except ImportError:
        raise SystemExit("hair_neural benchmark: needs torch")
    only = f"_{args.scenes[0]}" if len(args.scenes) == 1 else ""  # one scene per call on the GPU: one record each
    record_name = (f"hair_neural_{device.replace(':', '')}{only}{'_melanin' if args.melanin else ''}"
                   f"{'_strands' if args.strands else ''}{'_noside' if args.side_stream == 'off' else ''}"
                   f"{'_' + args.sigma_output if args.sigma_output else ''}"
                   f"{f'_ahead{args.train_ahead}' if args.train_ahead is not None else ''}"
                   f"{'_' + args.tag if args.tag else ''}")
    data = usd_scenes.default_scene_path().rsplit("/", 1)[0]
    for name in args.scenes:
        path = f"{data}/{name}.usda"
        scene = usd_scenes.load(path)
        variant = {}
        if args.strands is not None:  # procedural hair in place of the scene's own (as benchmarks.hair_pt)
            scene, variant["strands"] = hair_scene(args.strands, styles[name]), args.strands
            if name != "hair_small":
                variant["style"] = styles[name]
            name = f"{name}_{args.strands}_strands"
        if args.melanin is not None:
            scene, variant["melanin"] = with_melanin(scene, args.melanin), list(args.melanin)
            name = f"{name}_melanin_{args.melanin[0]:g}_{args.melanin[1]:g}"
        ds = upload(scene, device)  # one upload and curve BVH for every render below
        ref, info = reference(path, scene, res, args.ref_spp, device, variant=variant, dscene=ds)
        print(f"{name}: reference {args.ref_spp} spp ({info['seconds']:.1f} s when rendered)", flush=True)
        for m in ("hair-pt", "hair-neural", "hair-nrc"):  # compile outside every timing
            render_with_stats(scene, m, RenderOptions(spp=1, device=device, resolution=(8, 8), beta=1, extra={**extra, "warmup_records": 64}), ds)
        rows = [run(scene, "hair-pt", s, 100, device, res, extra, args.reps, ref, ds) for s in args.pt_spp]
        for k in args.samples_per_iteration:
            ek = {**extra, "samples_per_iteration": k}
            for beta in args.betas:
                rows += [{**run(scene, "hair-neural", s, beta, device, res, ek, args.reps, ref, ds), "spi": k} for s in args.neural_spp]
            for beta in args.nrc_betas:
                rows += [{**run(scene, "hair-nrc", s, beta, device, res, ek, args.reps, ref, ds), "spi": k} for s in args.neural_spp]
        pt = [r for r in rows if r["method"] == "hair-pt"]
        floor_1024 = min(r["relmse"] * r["spp"] for r in pt) / 1024.0  # hair-pt noise at 1024 spp (slope -1)
        sp, psp = speedups(rows), []  # the peer's rows come after the record is first saved
        best = max((s for s in sp if s["method"] == "hair-neural" and s["beta"] <= 5), key=lambda s: s["speedup"], default=None)
        breakdown = {}
        kb = args.samples_per_iteration[-1]
        for m, beta in [("hair-neural", b) for b in args.betas] + [("hair-nrc", b) for b in args.nrc_betas]:
            _, st = render_with_stats(scene, m, RenderOptions(spp=args.neural_spp[-1], device=device, resolution=tuple(res), beta=beta,
                                                              extra={**extra, "samples_per_iteration": kb, "profile": True}), ds)
            breakdown[f"{m}@{beta} spi {kb}"] = {"stage_shares": st.get("stage_shares"), "stage_seconds": st.get("stage_seconds"),
                                        "warmup_seconds": st["stages"]["warmup"]}
        rec["scenes"][name] = {"plot": None, "reference": info, "rows": rows, "speedups": sp, "best_speedup_beta_le_5": best,
                               "peer_speedups": psp,
                               "hair_pt_relmse_at_1024spp": floor_1024, "breakdown": breakdown}
        if args.peer_spp:  # saved first: Dr.Jit has aborted the whole process on dense hair (CUDA)
            save(record_name, rec)
            peer = {"isolate": args.peer_process == "own"}
            rows += [run(scene, "mitsuba-path", s, 100, device, res, peer, args.reps, ref, ds) for s in args.peer_spp]
            psp = rec["scenes"][name]["peer_speedups"] = peer_speedups(rows)
        png = plot(name, rows, device)
        rec["scenes"][name]["plot"] = str(png) if png else None
        if best:
            print(f"  best equal-error speed-up at beta <= 5: {best['speedup']:.2f}x (beta {best['beta']}, "
                  f"{best['spp']} spp, {best['spi']} per iteration); hair-pt relMSE at 1024 spp ~ {floor_1024:.2e}", flush=True)
        for q in psp:
            print(f"  vs {q['peer']}: hair-neural beta {q['beta']} spi {q['spi']} spp {q['spp']}: {q['speedup']:.2f}x "
                  f"({q['bound']}; peer {q['peer_seconds_equal_error'] * 1e3:.0f} ms to relMSE {q['relmse']:.2e})", flush=True)
        for k, b in breakdown.items():
            print(f"  {k}: {b['stage_shares']}", flush=True)
    print("wrote", save(record_name, rec))


if __name__ == "__main__":
    main()
