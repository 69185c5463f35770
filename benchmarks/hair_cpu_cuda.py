"""hair-pt on the CPU against the same render on CUDA: both EXRs from `warp-render --method
hair-pt` with the same scene, resolution, spp and seed, so both devices trace the same paths
and differ only where floating point (CUDA's fast_math) moves one. Reports per channel the
image means and their relative difference, and the share of pixels that agree to 1e-3. With
--other-seeds (the CPU render again with other --seed values), also the relative standard
deviation of the seeds' means (CPU.exr's included): the noise scale of a mean.

    python -m benchmarks.hair_cpu_cuda CPU.exr CUDA.exr [--other-seeds SEED1.exr ...] [--tag T]
"""
from __future__ import annotations

import argparse

import numpy as np

from usd_scenes.film import read_exr

from .common import provenance, save


def channel_means(img: np.ndarray) -> np.ndarray:
    return img[..., :3].astype(np.float64).mean((0, 1))


def compare(cpu: np.ndarray, cuda: np.ndarray) -> dict:
    if cpu.shape != cuda.shape:
        raise ValueError(f"image shapes differ: {cpu.shape} against {cuda.shape}")
    a, b = cpu[..., :3].astype(np.float64), cuda[..., :3].astype(np.float64)
    ma, mb = channel_means(a), channel_means(b)
    close = np.abs(a - b) <= 1e-3 * np.maximum(np.abs(a), 1e-6)
    return {"cpu_mean": ma.tolist(), "cuda_mean": mb.tolist(),
            "relative_difference": ((mb - ma) / np.maximum(np.abs(ma), 1e-30)).tolist(),
            "pixels_within_1e-3": float(close.all(-1).mean()),
            "non_finite": int((~np.isfinite(b)).any(-1).sum() + (~np.isfinite(a)).any(-1).sum())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cpu_exr")
    ap.add_argument("cuda_exr")
    ap.add_argument("--other-seeds", nargs="*", default=[], help="the CPU render with other seeds (noise scale)")
    ap.add_argument("--tag", default="")
    args = ap.parse_args()
    cpu = read_exr(args.cpu_exr)
    rec = {**provenance("cpu"), "cpu_exr": args.cpu_exr, "cuda_exr": args.cuda_exr,
           **compare(cpu, read_exr(args.cuda_exr))}
    fmt = lambda v: ", ".join(f"{x:+.2e}" for x in v)  # noqa: E731
    seeds = ""
    if args.other_seeds:
        means = np.array([channel_means(cpu)] + [channel_means(read_exr(p)) for p in args.other_seeds])
        rec["other_seed_exrs"] = args.other_seeds
        rec["seed_mean_relative_std"] = (means.std(0, ddof=1) / np.abs(means.mean(0))).tolist()
        seeds = f" (seed to seed, {len(means)} CPU seeds: {fmt(rec['seed_mean_relative_std'])})"
    print(f"CPU {args.cpu_exr} / CUDA {args.cuda_exr}: mean relative difference {fmt(rec['relative_difference'])}"
          f"{seeds}; {100 * rec['pixels_within_1e-3']:.1f} % of pixels within 1e-3; non-finite {rec['non_finite']}")
    save(f"hair_cpu_cuda{'_' + args.tag if args.tag else ''}", rec)


if __name__ == "__main__":
    main()
