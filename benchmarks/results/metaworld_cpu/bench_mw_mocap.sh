#!/usr/bin/env bash
# Issue 38: the five MetaWorld tasks with --env.action_reference=mocap through the benchmark command, seed 0 of ours.
# drawer/faucet/window: the lanes' recordings and trainings (<runs>/mocap, task.sh: the same flags as the benchmark's
# training) moved into the benchmark's layout; door-open and handle-pull: recorded and trained by the benchmark itself.
set -u
M=<runs>/bench_mw_mocap; D=<runs>/mwdata_mocap; mkdir -p $M/logs $D
for T in drawer-open-v3 faucet-open-v3 window-open-v3; do
  [ -e $D/$T ] || mv <runs>/mocap/data/mw_${T}_mocap $D/$T
  mkdir -p $M/$T/train/objectcentric_act
  [ -e $M/$T/train/objectcentric_act/seed0 ] || mv <runs>/mocap/train/mw_${T}_mocap_s0 $M/$T/train/objectcentric_act/seed0
  [ -e $M/logs/train_objectcentric_act_seed_0_$T.log ] || cp <runs>/mocap/train_${T}_s0.log $M/logs/train_objectcentric_act_seed_0_$T.log
done
cd <repo>; export PYTHONPATH=<repo>:<repo>/envs MUJOCO_GL=egl OMP_NUM_THREADS=1
echo "$(date -u +%FT%TZ) bench_mw_mocap start $(git rev-parse --short HEAD) (load $(cut -d' ' -f1-3 /proc/loadavg))" >> $M/times.log
.venv/bin/lerobot-door-benchmark --preset=cpu --env.type=metaworld_pointcloud --env.action_reference=mocap \
  --tasks="[${TASKS:-door-open-v3,handle-pull-v3,drawer-open-v3,faucet-open-v3,window-open-v3}]" \
  --policies='[objectcentric_act]' --seeds='[0]' --dataset_root=$D --output_dir=$M --measure_speed=false \
  --local_jobs=${JOBS:-2} >> $M/bench.log 2>&1
echo "$(date -u +%FT%TZ) bench_mw_mocap end rc=$? (load $(cut -d' ' -f1-3 /proc/loadavg))" >> $M/times.log
