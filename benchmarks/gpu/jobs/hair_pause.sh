# #7, ~3 min: the megakernel frame (100k strands, 1024^2, 256 spp, reps 2) of the tree before
# the paused traversals (.base, unpacked to /tmp/base by call A) and of this tree at pauses
# 0 / 0.5 / 0.25 / 0.75, then the base again. Carry .gpuc (both trees' kernels) and .base in call A.
# Run from a checkout of 56b862e: the paused traversals were reverted in ce5e463 (RESULTS.md, "Session 24").
source benchmarks/gpu/jobs/site.sh
f="python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 2"
base="cd /tmp/base && WARP_PBR_COMMIT=${BASE_COMMIT:?set BASE_COMMIT} PYTHONPATH=/tmp/site:/tmp/base timeout 120"
bash benchmarks/gpu/job.sh "$base $f --tag pause_base1; cp benchmarks/results/hair_pt_cuda0_pause_base1.json \$OUT/results/" \
  "timeout 150 $f --pauses 0 0.5 0.25 0.75 --tag pause_sweep" \
  "$base $f --tag pause_base2; cp benchmarks/results/hair_pt_cuda0_pause_base2.json \$OUT/results/"
