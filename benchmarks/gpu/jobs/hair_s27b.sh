# #7, ~3 min: three traversal switches on this tree (branch s27b in /tmp/s27b: .base/s27b holds its
# warp_hair/curves.py and path_vertex.py), each alone and all together, the plain tree first and
# last: both stack loads of a pop issued at once (WARP_PBR_POP_BOTH), the children's records
# prefetched into L1 (WARP_PBR_PREFETCH), shadow rays asking the fibres before the head mesh
# (WARP_PBR_SHADOW_FIBRES_FIRST). 100k strands, 1024^2, 256 spp, reps 2.
# Call A (carry .gpu0 .gpuc .base):
#   bash benchmarks/gpu/jobs/a_unpack.sh && mkdir -p /tmp/s27b && cp -r . /tmp/s27b/ && cp -r .base/s27b/. /tmp/s27b/
source benchmarks/gpu/jobs/site.sh
f="cd /tmp/s27b && WARP_PBR_COMMIT=s27b PYTHONPATH=/tmp/site:/tmp/s27b timeout 100 python -m benchmarks.hair_pt --device cuda:0 --reps 2 --sections frame"
keep() { echo "; cp benchmarks/results/hair_pt_cuda0_$1.json \$OUT/results/"; }
all="WARP_PBR_POP_BOTH=1 WARP_PBR_PREFETCH=1 WARP_PBR_SHADOW_FIBRES_FIRST=1"
bash benchmarks/gpu/job.sh "$f --tag s27b_base1 $(keep s27b_base1)" \
  "WARP_PBR_POP_BOTH=1 $f --tag s27b_pop $(keep s27b_pop)" \
  "WARP_PBR_PREFETCH=1 $f --tag s27b_prefetch $(keep s27b_prefetch)" \
  "WARP_PBR_SHADOW_FIBRES_FIRST=1 $f --tag s27b_ff $(keep s27b_ff)" \
  "$all $f --tag s27b_all $(keep s27b_all)" \
  "$f --tag s27b_base2 $(keep s27b_base2)" \
  "cd /tmp/s27b && $all PYTHONPATH=/tmp/site:/tmp/s27b timeout 60 python -m pytest -q -p no:cacheprovider tests/test_curves.py -k cuda 2>&1 | tail -n 2"
cd "$OUT" && tar cf records.tar results && rm -rf results
