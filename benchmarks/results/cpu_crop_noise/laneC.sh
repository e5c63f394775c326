#!/usr/bin/env bash
cd <repo>; export MUJOCO_GL=egl OMP_NUM_THREADS=1
P=<runs>/bench_crop/train/objectcentric_act/seed0/checkpoints/last/pretrained_model
for V in 1 2 3 4; do
  E=<runs>/bench_crop/eval/objectcentric_act/seed0/ur5e/variation$V
  echo "$(date -u +%FT%TZ) crop s0 ur5e v$V eval start" >> <runs>/times.log
  .venv/bin/lerobot-eval --policy.path=$P --env.type=door --env.variation=$V --env.robot=ur5e --env.obs_type=clouds --env.cloud_source=crop --env.depth_noise=realsense_d435 --eval.n_episodes=20 --eval.batch_size=2 --seed=100000 --policy.device=cpu --output_dir=$E > <runs>/eval_crop_s0_ur5e_v$V.log 2>&1
  echo "$(date -u +%FT%TZ) crop s0 ur5e v$V eval end rc=$? $(python3 -c "import json;print(json.load(open('$E/eval_info.json'))['overall']['pc_success'])" 2>&1)" >> <runs>/times.log
done
