#!/usr/bin/env bash
# issue 38 (hp): record 40 demos with the smooth handle-pull expert, train the cpu preset seed 0 as mw_task.sh does.
set -u
cd <repo>
export PYTHONPATH=<repo>:<repo>/envs MUJOCO_GL=egl OMP_NUM_THREADS=1
B=<repo>/.venv/bin
T=handle-pull-v3
D=<runs>/hp/data/mw_${T}_smooth_mocap
O=<runs>/hp/train/mw_${T}_smooth_mocap_s0
log() { echo "$(date -u +%FT%TZ) $* (load $(cut -d' ' -f1-3 /proc/loadavg))" >> <runs>/hp/times.log; }
if [ ! -f "$D/meta/info.json" ]; then
  log "mocap record start"
  $B/lerobot-door-record --env.type=metaworld_pointcloud --env.task=$T --num_episodes=40 --repo_id=local/mw_${T}_smooth_mocap --root=$D --num_workers=1 --env.action_reference=mocap > <runs>/hp/rec_mocap.log 2>&1
  log "mocap record end rc=$?"
fi
[ "${RECORD_ONLY:-0}" = 1 ] && exit 0
if [ ! -f "$O/checkpoints/last/pretrained_model/model.safetensors" ]; then
  log "mocap train start"
  $B/lerobot-train --config_path=configs/objectcentric_act_cpu.json --policy.object_frame=object --dataset.repo_id=local/mw_${T}_smooth_mocap --dataset.root=$D --seed=0 --output_dir=$O > <runs>/hp/train_mocap.log 2>&1
  log "mocap train end rc=$?"
fi
