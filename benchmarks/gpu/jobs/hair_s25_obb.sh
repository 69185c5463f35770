# #7, ~5 min: oriented child boxes in the megakernel frame (100k strands, 1024^2, 256 spp, reps
# 2). Rows: this tree (73bc760 and later: vector loads, FMA slabs) at cap 80; one frame per node
# for both child boxes (101b1cc, from /tmp/obbt2) and a frame per child (65b3ddd, from
# /tmp/obbt), each laid over this tree, at caps 80 and 72; this tree at cap 72; the CUDA
# traversal tests of both; this tree's isolated exit and shadow rays. Records come back as one
# tar (a call returns at most eight files). The exp-s25 switches (bfce1a3, from /tmp/exp with
# WARP_PBR_OBB=1) are left out; in_tree runs them the same way.
# The overlays: for c in 65b3ddd:obbt 101b1cc:obbt2; do for f in warp_hair/curves.py
#   warp_hair/radix_bvh.py warp_hair/obb_build.py tests/test_curves.py; do d=.base/${c#*:};
#   mkdir -p $d/$(dirname $f); git show ${c%:*}:$f > $d/$f; done; done
# (both commits are in main's history through merges that kept none of their changes;
# precompile their kernels from worktrees of them: --only hair_pt curves obb_build, with the
# bundle's Warp 1.19, also under WARP_PBR_MAX_REGISTERS=hair_pt=72). Call A (carry .gpu0 .gpuc .base):
#   bash benchmarks/gpu/jobs/a_unpack.sh && for t in obbt obbt2; do mkdir -p /tmp/$t && cp -r . /tmp/$t/ && cp -r .base/$t/. /tmp/$t/; done
source benchmarks/gpu/jobs/site.sh
f="python -m benchmarks.hair_pt --device cuda:0 --reps 2"
in_tree() {  # tree commit tag sections env...: run in /tmp/<tree>, keep its record
  echo "cd /tmp/$1 && ${@:5} WARP_PBR_COMMIT=$2 PYTHONPATH=/tmp/site:/tmp/$1 timeout 120 $f --sections $4 --tag $3; cp benchmarks/results/hair_pt_cuda0_$3.json \$OUT/results/"
}
O="WARP_PBR_OBB=1"
C72="WARP_PBR_MAX_REGISTERS=hair_pt=72"
T="PYTHONPATH=/tmp/site:/tmp/obbt2 timeout 100 python -m pytest -q -x tests/test_curves.py -k 'cuda or test05d' 2>&1 | tail -n 5"
bash benchmarks/gpu/job.sh "timeout 100 $f --sections frame --tag s25b_base1" \
  "$(in_tree obbt2 101b1cc s25b_node frame)" \
  "$(in_tree obbt 65b3ddd s25b_port frame)" \
  "cd /tmp/obbt2 && $T" "cd /tmp/obbt && ${T//obbt2/obbt}" \
  "$(in_tree obbt2 101b1cc s25b_node72 frame $C72)" \
  "$(in_tree obbt 65b3ddd s25b_port72 frame $C72)" \
  "$C72 timeout 100 $f --sections frame --tag s25b_cap72" \
  "timeout 100 $f --sections secondary --tag s25b_base2" \
  "$(in_tree obbt2 101b1cc s25b_node_sec secondary)"
cd "$OUT" && tar cf records.tar results && rm -rf results
