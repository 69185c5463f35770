# #3, ~4 device minutes: stage 1 of the v1.5 table (KT 2022's axes, alpha and ratio linear; W1 on
# fresh samples; 1024 samples, 64 directions, 6000 steps: the CUDA defaults; 29.7 it/s on an H100).
# --no-iso-slice: the lambda = 1 nodes come from ltc_iso.npz through a CPU Warp lookup, which the
# bundle cannot compile; the CPU stage 2 (--stage1 FILE) puts them in.
source benchmarks/gpu/jobs/site.sh
bash benchmarks/gpu/job.sh "date -u +%T; timeout 420 python -m warp_ltc.fit aniso --device cuda:0 --stage1-only --no-iso-slice --out \$OUT/s1_v15.npz; date -u +%T"
