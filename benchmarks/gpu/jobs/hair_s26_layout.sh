# #7, ~4 min: the oriented-box tree (4524716 and later, cap 72) under data-only switches (node
# layout, segment splitting) and kernel ones (leaf climb on CUDA, threads per block), in one call,
# the baseline first and last. 100k strands, 1024^2, 256 spp, reps 2. Call A as a_unpack.sh.
source benchmarks/gpu/jobs/site.sh
f="timeout 100 python -m benchmarks.hair_pt --device cuda:0 --reps 2 --sections"
bash benchmarks/gpu/job.sh "$f frame --tag s26_base1" \
  "WARP_PBR_TREE_LAYOUT=depth $f frame --tag s26_depth" \
  "$f frame --split-aspect 16 --tag s26_split16" \
  "$f frame --split-aspect 5 --tag s26_split5" \
  "WARP_PBR_CUDA_LEAF_CLIMB=1 $f frame --tag s26_climb" \
  "WARP_PBR_KERNEL_OPTIONS='hair_pt:block_dim=64' $f frame --tag s26_bd64" \
  "WARP_PBR_KERNEL_OPTIONS='hair_pt:block_dim=256' $f frame --tag s26_bd256" \
  "$f secondary --tag s26_base_sec" \
  "WARP_PBR_TREE_LAYOUT=depth $f secondary --tag s26_depth_sec" \
  "$f frame --tag s26_base2"
cd "$OUT" && tar cf records.tar results && rm -rf results
