"""hair-pt against Mitsuba 3 on the bundled hair scenes: image means, one run.

    python -m benchmarks.hair_crosscheck --device cpu --scenes hair_dense hair_dense_curly

The tests cross-check the small hair scenes (tests/test_mitsuba_peer.py); the 50,000-strand
scenes take minutes per render on a CPU, so their check lives here. Both renderers see the same
converted scene (benchmarks/peers/mitsuba.py) at the same resolution, spp and depth. Reported
per scene: each one's per-channel image mean, and Mitsuba's relative difference from hair-pt
(whose noise at 32 x 32 and 1024 spp is about 0.1 % of the mean on dense hair). Writes
results/hair_crosscheck_<device>.json.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import usd_scenes
from usd_scenes.render import RenderOptions, render_with_stats

from .common import provenance, save


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--scenes", nargs="+", default=["hair_dense", "hair_dense_curly"])
    ap.add_argument("--resolution", type=int, default=32, help="square image side")
    ap.add_argument("--spp", type=int, default=1024)
    args = ap.parse_args()
    from .peers import methods as peer_methods  # registers mitsuba-path

    if peer_methods.mi is None:
        raise SystemExit("benchmarks.hair_crosscheck: needs Mitsuba 3 (pip install -e '.[peers]')")
    data = usd_scenes.default_scene_path().rsplit("/", 1)[0]
    rec = {**provenance(args.device), "resolution": args.resolution, "spp": args.spp, "scenes": {}}
    opts = RenderOptions(spp=args.spp, seed=0, device=args.device, resolution=(args.resolution,) * 2, progress=False)
    for name in args.scenes:
        scene = usd_scenes.load(f"{data}/{name}.usda")
        row = {}
        for method in ("hair-pt", "mitsuba-path"):
            t = time.perf_counter()
            img, _ = render_with_stats(scene, method, opts)
            row[method] = {"mean": img.reshape(-1, 3).astype(np.float64).mean(0).tolist(), "seconds": time.perf_counter() - t}
        ours, peer = (np.array(row[m]["mean"]) for m in ("hair-pt", "mitsuba-path"))
        row["mitsuba_relative_difference"] = (peer / ours - 1.0).tolist()
        rec["scenes"][name] = row
        print(name, {m: [round(v, 5) for v in row[m]["mean"]] for m in ("hair-pt", "mitsuba-path")},
              "mitsuba - ours:", [f"{100 * d:+.2f} %" for d in row["mitsuba_relative_difference"]], flush=True)
    print("wrote", save(f"hair_crosscheck_{args.device.replace(':', '')}", rec))


if __name__ == "__main__":
    main()
