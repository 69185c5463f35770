# #7, ~4 min: with fast_math on the hair_pt kernel (occupancy.OPTIONS since 2026-12-22), the
# register caps again (benchmarks.occupancy, 512^2 16 spp), then the 1024^2 256-spp frame as
# shipped, with the leaf climb compiled in on CUDA (WARP_PBR_CUDA_LEAF_CLIMB=1, --from-leaf 1 0),
# and as shipped again. Carry the kernel cache (.gpuc) with every variant precompiled.
source benchmarks/gpu/jobs/site.sh
f="python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 2"
bash benchmarks/gpu/job.sh \
  "timeout 150 python -m benchmarks.occupancy --device cuda:0 --kernels hair_pt --caps 0 128 96 80 64 --reps 3" \
  "timeout 80 $f --tag fast_a" \
  "WARP_PBR_CUDA_LEAF_CLIMB=1 timeout 100 $f --from-leaf 1 0 --tag fast_climb" \
  "timeout 80 $f --tag fast_b"
