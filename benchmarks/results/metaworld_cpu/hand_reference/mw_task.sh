#!/usr/bin/env bash
# One MetaWorld task: record 40 demos (if missing), train objectcentric_act cpu preset seed S, eval 50 episodes.
set -u
T=$1; S=${2:-0}; R=${3:-<repo>}
cd $R
export MUJOCO_GL=egl OMP_NUM_THREADS=1
B=$R/.venv/bin
D=<runs>/data/mw_$T
O=<runs>/train/mw_${T}_s$S
E=<runs>/eval/mw_${T}_s$S
log() { echo "$(date -u +%FT%TZ) $*" >> <runs>/times.log; }
if [ ! -f "$D/meta/info.json" ]; then
  log "$T record start"
  $B/lerobot-door-record --env.type=metaworld_pointcloud --env.task=$T --num_episodes=40 --repo_id=local/mw_$T --root=$D --num_workers=${WORKERS:-1} > <runs>/rec_$T.log 2>&1
  log "$T record end rc=$?"
fi
[ "${RECORD_ONLY:-0}" = 1 ] && exit 0
if [ ! -f "$O/checkpoints/last/pretrained_model/model.safetensors" ]; then
  log "$T s$S train start"
  $B/lerobot-train --config_path=configs/objectcentric_act_cpu.json --policy.object_frame=object --dataset.repo_id=local/mw_$T --dataset.root=$D --seed=$S --output_dir=$O > <runs>/train_${T}_s$S.log 2>&1
  log "$T s$S train end rc=$?"
fi
log "$T s$S eval start"
$B/lerobot-eval --policy.path=$O/checkpoints/last/pretrained_model --env.type=metaworld_pointcloud --env.task=$T --env.obs_type=clouds --eval.n_episodes=50 --eval.batch_size=1 --policy.device=cpu --seed=100000 --output_dir=$E > <runs>/eval_${T}_s$S.log 2>&1
log "$T s$S eval end rc=$? $(python3 -c "import json;print(json.load(open('$E/eval_info.json'))['overall']['pc_success'])" 2>&1)"
