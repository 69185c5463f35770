# #7, ~3 min: the 1024^2 256-spp megakernel frame (100k strands, reps 2) with segments split at
# box aspect 8 (the default), 16, 4 and none, then 8 again with 256 paths per launch (one launch).
# Carry .gpuc.
source benchmarks/gpu/jobs/site.sh
f="python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 2"
bash benchmarks/gpu/job.sh "timeout 80 $f --tag split8" "timeout 80 $f --split-aspect 16 --tag split16" \
  "timeout 80 $f --split-aspect 4 --tag split4" "timeout 80 $f --split-aspect 0 --tag split0" \
  "timeout 80 $f --samples-per-launch 256 --tag spl256"
