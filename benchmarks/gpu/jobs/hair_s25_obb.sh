# #7, ~4 min: oriented child boxes in the megakernel frame (100k strands, 1024^2, 256 spp, reps
# 2). Rows: this tree (73bc760 and later: vector loads, FMA slabs) at cap 80; the shipping form
# of the oriented boxes (65b3ddd, run from /tmp/obbt: this tree with its files laid over) at
# cap 80, the CUDA traversal tests of 65b3ddd, 65b3ddd at cap 72; this tree at cap 72; this tree's
# isolated exit and shadow rays. Records come back as one tar (a call returns at most eight
# files). The exp-s25 switches (bfce1a3, from /tmp/exp with WARP_PBR_OBB=1) were left out for
# want of device time; in_tree runs them the same way.
# The overlay: for f in warp_hair/curves.py warp_hair/radix_bvh.py warp_hair/obb_build.py
#   tests/test_curves.py; do mkdir -p .base/obbt/$(dirname $f); git show 65b3ddd:$f > .base/obbt/$f; done
# (65b3ddd is in main's history through a merge that kept none of its changes; precompile its
# kernels from a worktree of it.) Call A (carry .gpu0 .gpuc .base):
#   bash benchmarks/gpu/jobs/a_unpack.sh && mkdir -p /tmp/obbt && cp -r . /tmp/obbt/ && cp -r .base/obbt/. /tmp/obbt/
source benchmarks/gpu/jobs/site.sh
f="python -m benchmarks.hair_pt --device cuda:0 --reps 2"
in_tree() {  # tree commit tag sections env...: run in /tmp/<tree>, keep its record
  echo "cd /tmp/$1 && ${@:5} WARP_PBR_COMMIT=$2 PYTHONPATH=/tmp/site:/tmp/$1 timeout 120 $f --sections $4 --tag $3; cp benchmarks/results/hair_pt_cuda0_$3.json \$OUT/results/"
}
O="WARP_PBR_OBB=1"
C72="WARP_PBR_MAX_REGISTERS=hair_pt=72"
bash benchmarks/gpu/job.sh "timeout 100 $f --sections frame --tag s25b_base1" \
  "$(in_tree obbt 65b3ddd s25b_port frame)" \
  "cd /tmp/obbt && PYTHONPATH=/tmp/site:/tmp/obbt timeout 100 python -m pytest -q -x tests/test_curves.py -k 'cuda or test05d' 2>&1 | tail -n 5" \
  "$(in_tree obbt 65b3ddd s25b_port72 frame $C72)" \
  "$C72 timeout 100 $f --sections frame --tag s25b_cap72" \
  "timeout 100 $f --sections secondary --tag s25b_base2"
cd "$OUT" && tar cf records.tar results && rm -rf results
