#!/usr/bin/env bash
# MetaWorld task T, existing dataset D (local/<name>), train objectcentric_act cpu preset seed S, eval 50 episodes.
set -u
T=$1; D=$2; S=$3
cd <repo>
export MUJOCO_GL=egl OMP_NUM_THREADS=1 PYTHONPATH=<repo>:<repo>/envs
B=<repo>/.venv/bin
N=$(basename $D)
O=<runs>/train/${N}_s$S
E=<runs>/eval/${N}_s$S
log() { echo "$(date -u +%FT%TZ) $* (load $(cut -d' ' -f1-3 /proc/loadavg))" >> <runs>/times.log; }
if [ ! -f "$O/checkpoints/last/pretrained_model/model.safetensors" ]; then
  log "$N s$S train start"
  $B/lerobot-train --config_path=configs/objectcentric_act_cpu.json --policy.object_frame=object --dataset.repo_id=local/$N --dataset.root=$D --seed=$S --output_dir=$O > <runs>/train_${N}_s$S.log 2>&1
  log "$N s$S train end rc=$?"
fi
log "$N s$S eval start"
$B/lerobot-eval --policy.path=$O/checkpoints/last/pretrained_model --env.type=metaworld_pointcloud --env.task=$T --env.obs_type=clouds --eval.n_episodes=50 --eval.batch_size=1 --policy.device=cpu --seed=100000 --output_dir=$E > <runs>/eval_${N}_s$S.log 2>&1
log "$N s$S eval end rc=$? $(python3 -c "import json;print(json.load(open('$E/eval_info.json'))['overall']['pc_success'])" 2>&1)"
