# #7, ~2.5 min: main on the card the target names (ask for nvidia-h100-x1), then closest-hit rays
# asking the fibres before the head mesh (branch exitff-s27 in /tmp/exitff: .base/exitff holds
# its warp_hair/path_vertex.py; switch WARP_PBR_FIBRES_FIRST=1), main again. 100k strands, 1024^2,
# 256 spp, reps 2; the frame, the isolated rays, and the CUDA traversal tests.
# Call A (carry .gpu0 .gpuc .base; .gpuc may be stale, the hair kernels compile there in seconds):
#   bash benchmarks/gpu/jobs/a_unpack.sh && mkdir -p /tmp/exitff && cp -r . /tmp/exitff/ && cp -r .base/exitff/. /tmp/exitff/
source benchmarks/gpu/jobs/site.sh
f="timeout 100 python -m benchmarks.hair_pt --device cuda:0 --reps 2 --sections"
x="cd /tmp/exitff && export WARP_PBR_COMMIT=exitff-s27 PYTHONPATH=/tmp/site:/tmp/exitff WARP_PBR_FIBRES_FIRST=1 &&"
keep() { echo "; cp benchmarks/results/hair_pt_cuda0_$1.json \$OUT/results/"; }
bash benchmarks/gpu/job.sh "$f frame --tag s28_base1" \
  "$x $f frame --tag s28_exitff $(keep s28_exitff)" \
  "$f secondary --tag s28_base_sec" \
  "$f frame --tag s28_base2" \
  "timeout 100 python -m pytest -q -p no:cacheprovider tests/test_curves.py -k cuda 2>&1 | tail -n 2"
cd "$OUT" && tar cf records.tar results && rm -rf results
