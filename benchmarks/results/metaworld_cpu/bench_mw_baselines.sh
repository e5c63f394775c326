#!/usr/bin/env bash
# Issue 38: DP3 and the base-frame ablation, seed 0, on the five MetaWorld tasks (mocap), into the same results folder.
set -u
M=<runs>/bench_mw_mocap; D=<runs>/mwdata_mocap
cd <repo>; export PYTHONPATH=<repo>:<repo>/envs MUJOCO_GL=egl OMP_NUM_THREADS=1
echo "$(date -u +%FT%TZ) baselines start $(git rev-parse --short HEAD) (load $(cut -d' ' -f1-3 /proc/loadavg))" >> $M/times.log
.venv/bin/lerobot-door-benchmark --preset=cpu --env.type=metaworld_pointcloud --env.action_reference=mocap \
  --tasks='[drawer-open-v3,faucet-open-v3,window-open-v3,door-open-v3,handle-pull-v3]' \
  --policies="[${POLICIES:-objectcentric_act_base_frame,dp3}]" --seeds='[0]' --dataset_root=$D --output_dir=$M \
  --measure_speed=false --local_jobs=${JOBS:-1} >> $M/bench_baselines.log 2>&1
echo "$(date -u +%FT%TZ) baselines end rc=$? (load $(cut -d' ' -f1-3 /proc/loadavg))" >> $M/times.log
