# #7, ~4 min: main on the card the target names (ask for nvidia-h100-x1), then two switches
# prepared in session 27 and not yet timed, laid over this tree in /tmp/s28 (.base/s28 holds
# branch exitff-s27's warp_hair/path_vertex.py, persist-s27's warp_hair/pathtrace.py and ab-s27's
# warp_hair/curves.py): closest-hit rays asking the fibres before the head mesh
# (WARP_PBR_FIBRES_FIRST=1), persistent threads taking pixels from a shared counter
# (WARP_PBR_PERSISTENT=1), segment records interleaved (WARP_PBR_INTERLEAVED_SEGMENTS=1), each
# alone and all together; main
# again, its isolated rays, the CUDA traversal tests; and main with the whole frame in one launch
# and with 64-thread blocks (both options, no code). 100k strands, 1024^2, 256 spp, reps 2.
# The overlay (git-ignored), from the branches' commits:
#   mkdir -p .base/s28/warp_hair && git show e3a8fc7:warp_hair/path_vertex.py > .base/s28/warp_hair/path_vertex.py &&
#   git show b06afc0:warp_hair/pathtrace.py > .base/s28/warp_hair/pathtrace.py && git show 261ee23:warp_hair/curves.py > .base/s28/warp_hair/curves.py
# Call A (carry .gpu0 .gpuc .base; the hair kernels compile there in seconds if .gpuc is stale):
#   bash benchmarks/gpu/jobs/a_unpack.sh && mkdir -p /tmp/s28 && cp -r . /tmp/s28/ && cp -r .base/s28/. /tmp/s28/
source benchmarks/gpu/jobs/site.sh
f="timeout 100 python -m benchmarks.hair_pt --device cuda:0 --reps 2 --sections"
x() { echo "cd /tmp/s28 && export WARP_PBR_COMMIT=s28-prep PYTHONPATH=/tmp/site:/tmp/s28 $1 && $f frame --tag $2; cp benchmarks/results/hair_pt_cuda0_$2.json \$OUT/results/"; }
bash benchmarks/gpu/job.sh "$f frame --tag s28_base1" \
  "$(x WARP_PBR_FIBRES_FIRST=1 s28_exitff)" "$(x WARP_PBR_PERSISTENT=1 s28_persist)" \
  "$(x WARP_PBR_INTERLEAVED_SEGMENTS=1 s28_ab)" \
  "$(x "WARP_PBR_FIBRES_FIRST=1 WARP_PBR_PERSISTENT=1 WARP_PBR_INTERLEAVED_SEGMENTS=1" s28_all)" \
  "$f frame --samples-per-launch 256 --tag s28_spl256" \
  "WARP_PBR_KERNEL_OPTIONS='hair_pt:block_dim=64' $f frame --tag s28_bd64" \
  "$f frame --tag s28_base2" "$f secondary --tag s28_base_sec" \
  "cd /tmp/s28 && export PYTHONPATH=/tmp/site:/tmp/s28 WARP_PBR_FIBRES_FIRST=1 WARP_PBR_PERSISTENT=1 WARP_PBR_INTERLEAVED_SEGMENTS=1 && timeout 100 python -m pytest -q -p no:cacheprovider tests/test_curves.py -k cuda 2>&1 | tail -n 2"
cd "$OUT" && tar cf records.tar results && rm -rf results
