#!/usr/bin/env bash
cd <repo>
export MUJOCO_GL=egl OMP_NUM_THREADS=1
echo "$(date -u +%FT%TZ) sweep_crop start" >> <runs>/times.log
.venv/bin/lerobot-door-sweep --benchmark_dir=<runs>/bench_crop --grid=cpu --policies='[objectcentric_act]' --seed=0 --env.cloud_source=crop --env.depth_noise=realsense_d435 --local_jobs=1 > <runs>/sweep_crop.log 2>&1
echo "$(date -u +%FT%TZ) sweep_crop end rc=$?" >> <runs>/times.log
