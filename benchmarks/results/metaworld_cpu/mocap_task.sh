#!/usr/bin/env bash
# One MetaWorld task with --env.action_reference=mocap: record 40 demos, train cpu preset seed S, eval 50 episodes (tracking default and off).
set -u
T=$1; S=${2:-0}
cd <repo>
export PYTHONPATH=<repo>:<repo>/envs MUJOCO_GL=egl OMP_NUM_THREADS=1
B=<repo>/.venv/bin
M=<runs>/mocap
D=$M/data/mw_${T}_mocap
O=$M/train/mw_${T}_mocap_s$S
log() { echo "$(date -u +%FT%TZ) $* (load $(cut -d' ' -f1-3 /proc/loadavg))" >> $M/times.log; }
if [ ! -f "$D/meta/info.json" ]; then
  log "$T record start"
  $B/lerobot-door-record --env.type=metaworld_pointcloud --env.task=$T --env.action_reference=mocap --num_episodes=40 --repo_id=local/mw_${T}_mocap --root=$D --num_workers=1 > $M/rec_$T.log 2>&1
  log "$T record end rc=$? $(grep -i 'kept\|dropped\|threw' $M/rec_$T.log | tail -1)"
fi
if [ ! -f "$O/checkpoints/last/pretrained_model/model.safetensors" ]; then
  log "$T s$S train start"
  $B/lerobot-train --config_path=configs/objectcentric_act_cpu.json --policy.object_frame=object --dataset.repo_id=local/mw_${T}_mocap --dataset.root=$D --seed=$S --output_dir=$O > $M/train_${T}_s$S.log 2>&1
  log "$T s$S train end rc=$?"
fi
for mode in default notrack; do
  E=$M/eval/mw_${T}_mocap_s${S}_$mode
  X=""; [ $mode = notrack ] && X="--policy.contact_tracking=false"
  log "$T s$S eval $mode start"
  $B/lerobot-eval --policy.path=$O/checkpoints/last/pretrained_model --env.type=metaworld_pointcloud --env.task=$T --env.obs_type=clouds --env.action_reference=mocap --eval.n_episodes=50 --eval.batch_size=1 --policy.device=cpu --seed=100000 --output_dir=$E $X > $M/eval_${T}_s${S}_$mode.log 2>&1
  log "$T s$S eval $mode end rc=$? $(python3 -c "import json;print(json.load(open('$E/eval_info.json'))['overall']['pc_success'])" 2>&1)"
done
