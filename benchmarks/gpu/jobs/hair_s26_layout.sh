# #7, ~3 min: the oriented-box tree (4524716 and later, cap 72) under data-only switches (node
# layout, segment splitting) and kernel ones (leaf climb on CUDA, 64 threads per block), and 64-byte
# nodes (7e4b15c, branch q64-s26: the frame as an int16 quaternion) laid over this tree in /tmp/q64,
# in one call, the baseline first and last. 100k strands, 1024^2, 256 spp, reps 2.
# The overlay: for f in warp_hair/curves.py warp_hair/obb_build.py tests/test_curves.py; do
#   mkdir -p .base/q64/$(dirname $f); git show 7e4b15c:$f > .base/q64/$f; done
# Call A (carry .gpu0 .gpuc .base):
#   bash benchmarks/gpu/jobs/a_unpack.sh && mkdir -p /tmp/q64 && cp -r . /tmp/q64/ && cp -r .base/q64/. /tmp/q64/
source benchmarks/gpu/jobs/site.sh
f="timeout 100 python -m benchmarks.hair_pt --device cuda:0 --reps 2 --sections"
q="cd /tmp/q64 && WARP_PBR_COMMIT=7e4b15c PYTHONPATH=/tmp/site:/tmp/q64"
keep() { echo "; cp benchmarks/results/hair_pt_cuda0_$1.json \$OUT/results/"; }
bash benchmarks/gpu/job.sh "$f frame --tag s26_base1" \
  "$q $f frame --tag s26_q64 $(keep s26_q64)" \
  "$q timeout 100 python -m pytest -q -p no:cacheprovider tests/test_curves.py -k cuda 2>&1 | tail -n 3" \
  "WARP_PBR_TREE_LAYOUT=depth $f frame --tag s26_depth" \
  "$q WARP_PBR_TREE_LAYOUT=depth $f frame --tag s26_q64_depth $(keep s26_q64_depth)" \
  "WARP_PBR_CUDA_LEAF_CLIMB=1 $f frame --tag s26_climb" \
  "$f frame --split-aspect 16 --tag s26_split16" \
  "WARP_PBR_KERNEL_OPTIONS='hair_pt:block_dim=64' $f frame --tag s26_bd64" \
  "$f secondary --tag s26_base_sec" \
  "$q $f secondary --tag s26_q64_sec $(keep s26_q64_sec)" \
  "$f frame --tag s26_base2"
cd "$OUT" && tar cf records.tar results && rm -rf results
