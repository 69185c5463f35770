# #7, ~5 min: the 1024^2 256-spp frame (100k strands) with fast_math at register cap 80 (CAPS
# since 2026-12-22) against 128, alternating, then the whole hair_pt benchmark (every section,
# reps 1) as shipped. Carry the kernel cache (.gpuc).
source benchmarks/gpu/jobs/site.sh
f="python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 2"
bash benchmarks/gpu/job.sh \
  "timeout 80 $f --tag cap80_a" "WARP_PBR_MAX_REGISTERS=hair_pt=128 timeout 80 $f --tag cap128_a" \
  "timeout 80 $f --tag cap80_b" "WARP_PBR_MAX_REGISTERS=hair_pt=128 timeout 80 $f --tag cap128_b" \
  "timeout 240 python -m benchmarks.hair_pt --device cuda:0 --reps 1 --tag shipped"
