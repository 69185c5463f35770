# #7, ~4 min: the megakernel frame (100k strands, 1024^2, 256 spp, reps 2) of the tree before
# (.base/base.tar.xz), this tree (leaves tested by the whole warp at once, rays leaving a fibre
# search the fibres before the mesh) with each switched off in turn, the paired traversal of a
# vertex's shadow and next rays (.base/dual.tar.xz) with and without the warp-wide leaves;
# last, the CUDA brute-force traversal test of the paired tree, if pytest is there.
# Run from a checkout of 7822092 (reverted since), the second tree being 59240ae (RESULTS.md, "Session 24").
# Call A (carry .gpu0 .gpuc .base; .base/dual.tar.xz holds only the files that differ) unpacks both:
#   bash benchmarks/gpu/jobs/a_unpack.sh && mkdir -p /tmp/base /tmp/dual && xz -d < .base/base.tar.xz | tar x -C /tmp/base
#   && cp -r /tmp/base/. /tmp/dual/ && tar xJf .base/dual.tar.xz -C /tmp/dual
source benchmarks/gpu/jobs/site.sh
f="python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 2"
in_tree() {  # tree commit tag [env...]: run the frame in /tmp/<tree> and bring its record back
  echo "cd /tmp/$1 && ${@:4} WARP_PBR_COMMIT=$2 PYTHONPATH=/tmp/site:/tmp/$1 timeout 100 $f --tag $3; cp benchmarks/results/hair_pt_cuda0_$3.json \$OUT/results/"
}
bash benchmarks/gpu/job.sh "$(in_tree base ${BASE_COMMIT:?} leaves_base1)" \
  "timeout 100 $f --tag leaves_new" \
  "WARP_PBR_SPECULATIVE_LEAVES=0 timeout 100 $f --tag leaves_s0" \
  "WARP_PBR_FIBRES_FIRST=0 timeout 100 $f --tag leaves_f0" \
  "$(in_tree dual ${DUAL_COMMIT:?} leaves_pair)" \
  "$(in_tree dual $DUAL_COMMIT leaves_pair_s0 WARP_PBR_SPECULATIVE_LEAVES=0)" \
  "cd /tmp/dual && PYTHONPATH=/tmp/site:/tmp/dual timeout 100 python -m pytest -q -x tests/test_curves.py -k 'test05b and cuda' 2>&1 | tail -n 5"
