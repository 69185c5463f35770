# #7: leaves of 1, 2, 4 and 8 segments (radix_bvh.collapse_leaves), megakernel, 100k straight
# strands, 1024^2, 256 spp; leaf size 1 again last, as the drift check (~5 min).
source benchmarks/gpu/jobs/site.sh
bash benchmarks/gpu/job.sh "timeout 420 python -m benchmarks.hair_pt --device cuda:0 --sections secondary frame --reps 3 --leaf-sizes 1 2 4 8 1 --tag leaf"
