# #8: the online loop's GPU timeline (profile_neural.py, dense curly, k 1, ahead 0 and 2), then
# the straight dense hair as train_ahead_curly.sh without the peer (~6 min).
source benchmarks/gpu/jobs/site.sh
hair="python -m benchmarks.hair_neural --device cuda:0 --ref-spp 2048 --pt-spp 16 64 256 --neural-spp 64 256 --reps 1 --scenes hair_dense --nrc-betas"
bash benchmarks/gpu/job.sh \
  "date -u +%T; timeout 170 python benchmarks/gpu/jobs/profile_neural.py hair_dense_curly 32 1 0 2" \
  "date -u +%T; timeout 220 $hair --betas 1 5 --samples-per-iteration 1 2 4; date -u +%T"
