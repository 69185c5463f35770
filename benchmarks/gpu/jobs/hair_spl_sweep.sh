# #7, ~2 min: the 1024^2 256-spp megakernel frame (100k strands, reps 2) with 16 (the default),
# 32 and 64 paths per pixel per launch (path regeneration's batch), then 16 again. Carry .gpuc.
source benchmarks/gpu/jobs/site.sh
f="python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 2"
bash benchmarks/gpu/job.sh "timeout 80 $f --tag spl16" "timeout 80 $f --samples-per-launch 32 --tag spl32" \
  "timeout 80 $f --samples-per-launch 64 --tag spl64" "timeout 80 $f --tag spl16b"
