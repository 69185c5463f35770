# #7, ~4 min: the megakernel frame (100k strands, 1024^2, 256 spp, reps 2) of the tree before
# (.base, unpacked to /tmp/base by call A), this tree (leaves tested by the whole warp at once,
# rays leaving a fibre search the fibres before the mesh), each of the two switched off, then the
# base again; last, the CUDA brute-force traversal test if pytest is there. Carry .gpuc and .base in call A.
source benchmarks/gpu/jobs/site.sh
f="python -m benchmarks.hair_pt --device cuda:0 --sections frame --reps 2"
base="cd /tmp/base && WARP_PBR_COMMIT=${BASE_COMMIT:?set BASE_COMMIT} PYTHONPATH=/tmp/site:/tmp/base timeout 120"
cpb() { echo "; cp benchmarks/results/hair_pt_cuda0_$1.json \$OUT/results/"; }
bash benchmarks/gpu/job.sh "$base $f --tag leaves_base1 $(cpb leaves_base1)" \
  "timeout 100 $f --tag leaves_new" \
  "WARP_PBR_SPECULATIVE_LEAVES=0 timeout 100 $f --tag leaves_s0" \
  "WARP_PBR_FIBRES_FIRST=0 timeout 100 $f --tag leaves_f0" \
  "$base $f --tag leaves_base2 $(cpb leaves_base2)" \
  "timeout 100 python -m pytest -q -x tests/test_curves.py -k 'test05b and cuda' 2>&1 | tail -n 5"
