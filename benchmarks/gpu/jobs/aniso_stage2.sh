# #3: stage 2 (the joint refit through the lookup) and magnitude / Fresnel on the GPU, from a
# stage-1 file of aniso_stage1.sh carried in .gpufit/ (S1=<its name>); the table lands in $OUT.
source benchmarks/gpu/jobs/site.sh
: "${S1:?set S1 to the stage-1 file in .gpufit/}"
bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 520 python -m warp_ltc.fit aniso --device cuda:0 --stage1 .gpufit/$S1 --out \$OUT/table_$S1; date -u +%T"
