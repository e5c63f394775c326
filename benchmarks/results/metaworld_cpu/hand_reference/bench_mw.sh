#!/usr/bin/env bash
# Assemble this session's MetaWorld runs into the benchmark command's layout, then let the command finish them.
set -u
M=<runs>/bench_mw; mkdir -p $M <runs>/mwdata
for T in window-open-v3 faucet-open-v3; do
  [ -e <runs>/mwdata/$T ] || mv <runs>/data/mw_$T <runs>/mwdata/$T
  mkdir -p $M/$T/train/objectcentric_act $M/$T/eval/objectcentric_act
  [ -e $M/$T/train/objectcentric_act/seed0 ] || mv <runs>/train/mw_${T}_s0 $M/$T/train/objectcentric_act/seed0
  [ -e $M/$T/eval/objectcentric_act/seed0 ] || cp -r <runs>/eval/mw_${T}_s0 $M/$T/eval/objectcentric_act/seed0
  mkdir -p $M/logs; [ -e $M/logs/train_objectcentric_act_seed_0_$T.log ] || cp <runs>/train_${T}_s0.log $M/logs/train_objectcentric_act_seed_0_$T.log
done
cd <repo>; export MUJOCO_GL=egl OMP_NUM_THREADS=1
echo "$(date -u +%FT%TZ) bench_mw start" >> <runs>/times.log
.venv/bin/lerobot-door-benchmark --preset=cpu --env.type=metaworld_pointcloud --tasks='[window-open-v3,faucet-open-v3]' --policies='[objectcentric_act]' --seeds='[0]' --dataset_root=<runs>/mwdata --output_dir=$M --measure_speed=false --local_jobs=1 > <runs>/bench_mw.log 2>&1
echo "$(date -u +%FT%TZ) bench_mw end rc=$?" >> <runs>/times.log
