# #7, ~6 min: oriented child boxes in the megakernel frame (100k strands, 1024^2, 256 spp, reps
# 2). Rows: this tree (73bc760 and later: vector loads, FMA slabs) at caps 80 and 72; the
# shipping form of the oriented boxes (65b3ddd, run from /tmp/obbt: this tree with its files
# laid over) at caps 80 and 72. (The exp-s25 rows, bfce1a3 from /tmp/exp with WARP_PBR_OBB=1,
# were dropped for want of device time; in_tree runs them the same way.) Rows with `secondary` also time isolated exit and
# shadow rays. Last, the CUDA brute-force traversal tests of 65b3ddd. Records come back as one
# tar (a call returns at most eight files).
# Call A (carry .gpu0 .gpuc .base): bash benchmarks/gpu/jobs/a_unpack.sh && mkdir -p /tmp/exp
#   /tmp/obbt && cp -r . /tmp/exp/ && cp -r . /tmp/obbt/ && cp .base/exp/*.py /tmp/exp/warp_hair/
#   && cp -r .base/obbt/. /tmp/obbt/   (.base/exp holds 3986daf's radix_bvh.py beside the switches)
source benchmarks/gpu/jobs/site.sh
f="python -m benchmarks.hair_pt --device cuda:0 --reps 2"
in_tree() {  # tree commit tag sections env...: run in /tmp/<tree>, keep its record
  echo "cd /tmp/$1 && ${@:5} WARP_PBR_COMMIT=$2 PYTHONPATH=/tmp/site:/tmp/$1 timeout 120 $f --sections $4 --tag $3; cp benchmarks/results/hair_pt_cuda0_$3.json \$OUT/results/"
}
O="WARP_PBR_OBB=1"
C72="WARP_PBR_MAX_REGISTERS=hair_pt=72"
bash benchmarks/gpu/job.sh "timeout 100 $f --sections frame --tag s25b_base1" \
  "$(in_tree obbt 65b3ddd s25b_port 'secondary frame')" \
  "$(in_tree obbt 65b3ddd s25b_port72 frame $C72)" \
  "$C72 timeout 100 $f --sections frame --tag s25b_cap72" \
  "timeout 100 $f --sections secondary frame --tag s25b_base2" \
  "cd /tmp/obbt && PYTHONPATH=/tmp/site:/tmp/obbt timeout 100 python -m pytest -q -x tests/test_curves.py -k 'cuda or test05d' 2>&1 | tail -n 5"
cd "$OUT" && tar cf records.tar results && rm -rf results
