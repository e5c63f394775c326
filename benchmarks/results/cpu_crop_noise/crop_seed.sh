#!/usr/bin/env bash
# Door world, crop + realsense_d435: record 40 demos (if missing), train objectcentric_act cpu preset seed S, eval v1-4 (20 episodes).
set -u
S=${1:-0}; ROBOT=${ROBOT:-panda}
cd <repo>
export MUJOCO_GL=egl OMP_NUM_THREADS=1
B=<repo>/.venv/bin
D=<runs>/data/door_crop
O=<runs>/train/door_crop_s$S
SENS="--env.cloud_source=crop --env.depth_noise=realsense_d435"
log() { echo "$(date -u +%FT%TZ) $*" >> <runs>/times.log; }
if [ ! -f "$D/meta/info.json" ]; then
  log "crop record start"
  $B/lerobot-door-record --env.variation=1 $SENS --num_episodes=40 --seed=0 --repo_id=local/door_crop --root=$D --num_workers=${WORKERS:-1} > <runs>/rec_crop.log 2>&1
  log "crop record end rc=$?"
fi
[ "${RECORD_ONLY:-0}" = 1 ] && exit 0
if [ ! -f "$O/checkpoints/last/pretrained_model/model.safetensors" ]; then
  log "crop s$S train start"
  $B/lerobot-train --config_path=configs/objectcentric_act_cpu.json --dataset.repo_id=local/door_crop --dataset.root=$D --seed=$S --policy.device=cpu --output_dir=$O > <runs>/train_crop_s$S.log 2>&1
  log "crop s$S train end rc=$?"
fi
for V in ${VARS:-1 2 3 4}; do
  E=<runs>/eval/door_crop_s${S}_${ROBOT}_v$V
  log "crop s$S $ROBOT v$V eval start"
  $B/lerobot-eval --policy.path=$O/checkpoints/last/pretrained_model --env.type=door --env.variation=$V --env.robot=$ROBOT --env.obs_type=clouds $SENS --eval.n_episodes=20 --eval.batch_size=2 --seed=100000 --policy.device=cpu --output_dir=$E > <runs>/eval_crop_s${S}_${ROBOT}_v$V.log 2>&1
  log "crop s$S $ROBOT v$V eval end rc=$? $(python3 -c "import json;print(json.load(open('$E/eval_info.json'))['overall']['pc_success'])" 2>&1)"
done
