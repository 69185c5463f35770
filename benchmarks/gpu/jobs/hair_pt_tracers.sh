# #7: megakernel against the wavefront tracers, 100k strands, 1024^2, 256 spp (~3 min).
source benchmarks/gpu/jobs/site.sh
bash benchmarks/gpu/job.sh "timeout 330 python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 3 --tracers megakernel wavefront wavefront-fused"
