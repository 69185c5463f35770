# #7, ~5 min: oriented child boxes (WARP_PBR_OBB=1, warp_hair/obb_build.py) in the megakernel
# frame (100k strands, 1024^2, 256 spp, reps 2), with scalar and vector loads and at caps 80 /
# 72, run from /tmp/exp (bfce1a3: 3986daf with session 25's switches), against this tree
# (73bc760: vector loads and FMA slabs, as the switches had them) at caps 80 and 72; the OBB
# rows and the base's second run also time the isolated exit / shadow rays (--sections
# secondary). Last, the CUDA brute-force traversal tests with OBB nodes and of this tree.
# Call A as for hair_s25_switches.sh (carry .gpu0 .gpuc .base; .base/exp also holds 3986daf's radix_bvh.py).
source benchmarks/gpu/jobs/site.sh
f="python -m benchmarks.hair_pt --device cuda:0 --reps 2"
exp() {  # tag sections env...
  echo "cd /tmp/exp && ${@:3} WARP_PBR_COMMIT=${EXP_COMMIT:?set EXP_COMMIT} PYTHONPATH=/tmp/site:/tmp/exp timeout 120 $f --sections $2 --tag $1; cp benchmarks/results/hair_pt_cuda0_$1.json \$OUT/results/"
}
O="WARP_PBR_OBB=1"
V="WARP_PBR_VEC_LOADS=1"
bash benchmarks/gpu/job.sh "timeout 100 $f --sections frame --tag s25b_base1" \
  "$(exp s25b_obb 'secondary frame' $O)" \
  "$(exp s25b_obbvec 'secondary frame' $O $V WARP_PBR_FMA_SLAB=1)" \
  "$(exp s25b_obbvec72 frame $O $V WARP_PBR_MAX_REGISTERS=hair_pt=72)" \
  "WARP_PBR_MAX_REGISTERS=hair_pt=72 timeout 100 $f --sections frame --tag s25b_cap72" \
  "timeout 100 $f --sections secondary frame --tag s25b_base2" \
  "cd /tmp/exp && $O $V PYTHONPATH=/tmp/site:/tmp/exp timeout 100 python -m pytest -q -x tests/test_curves.py -k 'cuda' 2>&1 | tail -n 5" \
  "timeout 100 python -m pytest -q -x tests/test_curves.py -k 'cuda' 2>&1 | tail -n 5"
