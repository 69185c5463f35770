# #7, ~4 min: the traversal loop with fewer live values (branch-free push, the hit's record
# rebuilt after the loop; branch lean-s27, laid over this tree in /tmp/lean), the 64-byte nodes
# (7e4b15c, /tmp/q64), and data-only switches (depth-first numbering, split aspect), against this
# tree first and last. 100k strands, 1024^2, 256 spp, reps 2.
# The overlays: .base/q64 holds 7e4b15c's warp_hair/curves.py, obb_build.py, tests/test_curves.py;
# .base/lean the branch's warp_hair/curves.py.
# Call A (carry .gpu0 .gpuc .base):
#   bash benchmarks/gpu/jobs/a_unpack.sh && for v in q64 lean; do mkdir -p /tmp/$v && cp -r . /tmp/$v/ && cp -r .base/$v/. /tmp/$v/; done
source benchmarks/gpu/jobs/site.sh
f="timeout 100 python -m benchmarks.hair_pt --device cuda:0 --reps 2 --sections"
ov() { echo "cd /tmp/$1 && WARP_PBR_COMMIT=$2 PYTHONPATH=/tmp/site:/tmp/$1"; }
keep() { echo "; cp benchmarks/results/hair_pt_cuda0_$1.json \$OUT/results/"; }
t="timeout 100 python -m pytest -q -p no:cacheprovider tests/test_curves.py -k cuda 2>&1 | tail -n 3"
bash benchmarks/gpu/job.sh "$f frame --tag s27_base1" \
  "$(ov lean lean-s27) $f frame --tag s27_lean $(keep s27_lean)" \
  "$(ov lean lean-s27) $t" \
  "$(ov q64 7e4b15c) $f frame --tag s27_q64 $(keep s27_q64)" \
  "$(ov q64 7e4b15c) $t" \
  "WARP_PBR_TREE_LAYOUT=depth $f frame --tag s27_depth" \
  "$f frame --split-aspect 16 --tag s27_split16" \
  "$f frame --split-aspect 0 --tag s27_split0" \
  "$(ov lean lean-s27) $f secondary --tag s27_lean_sec $(keep s27_lean_sec)" \
  "$f secondary --tag s27_base_sec" \
  "$f frame --tag s27_base2"
cd "$OUT" && tar cf records.tar results && rm -rf results
