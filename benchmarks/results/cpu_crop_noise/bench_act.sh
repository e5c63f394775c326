#!/usr/bin/env bash
cd <repo>
export MUJOCO_GL=egl OMP_NUM_THREADS=1 PYTHONPATH=<repo>:<repo>/envs
echo "$(date -u +%FT%TZ) bench_act start" >> <runs>/times.log
.venv/bin/lerobot-door-benchmark --preset=cpu --policies='[act]' --seeds='[0]' --eval_robots='[panda]' --dataset_root=<runs>/data/door_crop --env.cloud_source=crop --env.depth_noise=realsense_d435 --output_dir=<runs>/bench_crop --measure_speed=false --local_jobs=1 > <runs>/bench_act.log 2>&1
echo "$(date -u +%FT%TZ) bench_act end rc=$?" >> <runs>/times.log
