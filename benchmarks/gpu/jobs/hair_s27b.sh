# #7, ~3 min: three traversal switches on this tree (branch s27b in /tmp/s27b: .base/s27b holds its
# warp_hair/curves.py and path_vertex.py), each alone and all together, the plain tree first and
# last: both stack loads of a pop issued at once (WARP_PBR_POP_BOTH), the children's records
# prefetched into L1 (WARP_PBR_PREFETCH), shadow rays asking the fibres before the head mesh
# (WARP_PBR_SHADOW_FIBRES_FIRST). 100k strands, 1024^2, 256 spp, reps 2.
# Call A (carry .gpu0 .gpuc .base):
#   bash benchmarks/gpu/jobs/a_unpack.sh && mkdir -p /tmp/s27b && cp -r . /tmp/s27b/ && cp -r .base/s27b/. /tmp/s27b/
source benchmarks/gpu/jobs/site.sh
run() { echo "cd /tmp/s27b && export WARP_PBR_COMMIT=s27b PYTHONPATH=/tmp/site:/tmp/s27b $1 && timeout 100 python -m benchmarks.hair_pt --device cuda:0 --reps 2 --sections frame --tag $2; cp benchmarks/results/hair_pt_cuda0_$2.json \$OUT/results/"; }
all="WARP_PBR_POP_BOTH=1 WARP_PBR_PREFETCH=1 WARP_PBR_SHADOW_FIBRES_FIRST=1"
bash benchmarks/gpu/job.sh "$(run X=0 s27b_base1)" "$(run WARP_PBR_POP_BOTH=1 s27b_pop)" \
  "$(run WARP_PBR_PREFETCH=1 s27b_prefetch)" "$(run WARP_PBR_SHADOW_FIBRES_FIRST=1 s27b_ff)" \
  "$(run "$all" s27b_all)" "$(run X=0 s27b_base2)" \
  "cd /tmp/s27b && export $all PYTHONPATH=/tmp/site:/tmp/s27b && timeout 60 python -m pytest -q -p no:cacheprovider tests/test_curves.py -k cuda 2>&1 | tail -n 2"
cd "$OUT" && tar cf records.tar results && rm -rf results
