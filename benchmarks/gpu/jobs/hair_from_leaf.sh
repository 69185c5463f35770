# #7: rays leaving a fibre traversed from their segment's leaf (1) or the root (0), alternating in one call; 100k strands, 1024^2, 256 spp, megakernel and wavefront (~4 min).
# Since 7a12fa2 the climb is compiled out on CUDA, so both starts give the same rows there.
source benchmarks/gpu/jobs/site.sh
bash benchmarks/gpu/job.sh "timeout 420 python -m benchmarks.hair_pt --device cuda:0 --sections secondary frame --reps 2 --from-leaf 1 0 1 0 --tracers megakernel wavefront --tag from_leaf"
