#!/usr/bin/env bash
# 50-episode standard protocol (as mw_task.sh) of the mocap-reference checkpoint; EXTRA: policy overrides.
cd <repo>
export PYTHONPATH=<repo>:<repo>/envs MUJOCO_GL=egl OMP_NUM_THREADS=1
O=<runs>/hp/train/mw_handle-pull-v3_smooth_mocap_s0
E=<runs>/hp/eval/mw_handle-pull-v3_smooth_mocap_s0${NAME:+_$NAME}
log() { echo "$(date -u +%FT%TZ) $* (load $(cut -d' ' -f1-3 /proc/loadavg))" >> <runs>/hp/times.log; }
log "mocap eval ${NAME:-default} start"
.venv/bin/lerobot-eval --policy.path=$O/checkpoints/last/pretrained_model --env.type=metaworld_pointcloud --env.task=handle-pull-v3 --env.obs_type=clouds --env.action_reference=mocap --eval.n_episodes=50 --eval.batch_size=1 --policy.device=cpu --seed=100000 --output_dir=$E ${EXTRA:-} > <runs>/hp/eval_mocap${NAME:+_$NAME}.log 2>&1
log "mocap eval ${NAME:-default} end rc=$? $(python3 -c "import json;print(json.load(open('$E/eval_info.json'))['overall']['pc_success'])" 2>&1)"
