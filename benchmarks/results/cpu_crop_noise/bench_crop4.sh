#!/usr/bin/env bash
cd <repo>
export MUJOCO_GL=egl OMP_NUM_THREADS=1
echo "$(date -u +%FT%TZ) bench_crop4 start" >> <runs>/times.log
.venv/bin/lerobot-door-benchmark --preset=cpu --policies='[objectcentric_act]' --seeds='[0,1,2,1000]' --eval_robots='[panda,ur5e]' --dataset_root=<runs>/data/door_crop --env.cloud_source=crop --env.depth_noise=realsense_d435 --output_dir=<runs>/bench_crop --measure_speed=false --local_jobs=1 > <runs>/bench_crop4.log 2>&1
echo "$(date -u +%FT%TZ) bench_crop4 end rc=$?" >> <runs>/times.log
