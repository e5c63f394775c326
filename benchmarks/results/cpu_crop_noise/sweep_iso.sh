#!/usr/bin/env bash
# the crop + noise sweep again with the isolated-point cut (integ), seed 0
cd <repo>
export MUJOCO_GL=egl OMP_NUM_THREADS=1 PYTHONPATH=<repo>:<repo>/envs
while pgrep -f laneD.sh >/dev/null; do sleep 10; done
echo "$(date -u +%FT%TZ) sweep_iso start" >> <runs>/times.log
<repo>/.venv/bin/lerobot-door-sweep --benchmark_dir=<runs>/bench_crop --grid=cpu --policies='[objectcentric_act]' --seed=0 --env.cloud_source=crop --env.depth_noise=realsense_d435 --local_jobs=2 --output_dir=<runs>/bench_crop/sweep/cpu_crop_noise_isolated > <runs>/sweep_iso.log 2>&1
echo "$(date -u +%FT%TZ) sweep_iso end rc=$?" >> <runs>/times.log
