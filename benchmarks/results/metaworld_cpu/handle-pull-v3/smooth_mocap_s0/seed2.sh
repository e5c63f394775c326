#!/usr/bin/env bash
# handle-pull-v3, smooth expert + action_reference=mocap dataset: train cpu preset seed S, eval 50 episodes (tracking off and default).
set -u
S=$1
cd <repo>
export PYTHONPATH=<repo>:<repo>/envs MUJOCO_GL=egl OMP_NUM_THREADS=1
B=<repo>/.venv/bin
T=handle-pull-v3
D=<runs>/hp/data/mw_${T}_smooth_mocap
O=<runs>/hp/train/mw_${T}_smooth_mocap_s$S
log() { echo "$(date -u +%FT%TZ) $* (load $(cut -d' ' -f1-3 /proc/loadavg))" >> <runs>/hp/times.log; }
if [ ! -f "$O/checkpoints/last/pretrained_model/model.safetensors" ]; then
  log "mocap s$S train start"
  $B/lerobot-train --config_path=configs/objectcentric_act_cpu.json --policy.object_frame=object --dataset.repo_id=local/mw_${T}_smooth_mocap --dataset.root=$D --seed=$S --output_dir=$O > <runs>/hp/train_mocap_s$S.log 2>&1
  log "mocap s$S train end rc=$?"
fi
for mode in notrack; do
  E=<runs>/hp/eval/mw_${T}_smooth_mocap_s${S}_$mode
  X=""; [ $mode = notrack ] && X="--policy.contact_tracking=false"
  log "mocap s$S eval $mode start"
  $B/lerobot-eval --policy.path=$O/checkpoints/last/pretrained_model --env.type=metaworld_pointcloud --env.task=$T --env.obs_type=clouds --env.action_reference=mocap --eval.n_episodes=50 --eval.batch_size=1 --policy.device=cpu --seed=100000 --output_dir=$E $X > <runs>/hp/eval_mocap_s${S}_$mode.log 2>&1
  log "mocap s$S eval $mode end rc=$? $(python3 -c "import json;print(json.load(open('$E/eval_info.json'))['overall']['pc_success'])" 2>&1)"
done
