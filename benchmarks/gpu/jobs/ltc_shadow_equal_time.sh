# #6: equal-time MSE against the PT, grid variants included, shadow_box and default.usda (~3 min).
source benchmarks/gpu/jobs/site.sh
bash benchmarks/gpu/job.sh "timeout 500 python -m benchmarks.ltc_shadow --device cuda:0 --sections equal_time --reps 5"
