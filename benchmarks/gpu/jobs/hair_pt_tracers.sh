# #7: PLOC-built tree's ray rates, then the megakernel against the wavefront tracers (sorted too), 100k strands, 1024^2, 256 spp (~4 min).
source benchmarks/gpu/jobs/site.sh
bash benchmarks/gpu/job.sh "timeout 400 python -m benchmarks.hair_pt --device cuda:0 --sections secondary frame --reps 3 --tracers megakernel wavefront wavefront-fused wavefront-sorted"
