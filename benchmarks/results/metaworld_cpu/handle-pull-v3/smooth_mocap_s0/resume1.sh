#!/usr/bin/env bash
# handle-pull mocap seed 1: resume the stopped training from its step-2000 checkpoint, then the 50-episode eval with tracking off.
cd <repo>
export PYTHONPATH=<repo>:<repo>/envs MUJOCO_GL=egl OMP_NUM_THREADS=1
B=<repo>/.venv/bin
O=<runs>/hp/train/mw_handle-pull-v3_smooth_mocap_s1
E=<runs>/hp/eval/mw_handle-pull-v3_smooth_mocap_s1_notrack
log() { echo "$(date -u +%FT%TZ) $* (load $(cut -d' ' -f1-3 /proc/loadavg))" >> <runs>/hp/times.log; }
log "mocap s1 resume start"
$B/lerobot-train --config_path=$O/checkpoints/last/pretrained_model/train_config.json --resume=true > <runs>/hp/train_mocap_s1_resume.log 2>&1
log "mocap s1 resume end rc=$?"
log "mocap s1 eval notrack start"
$B/lerobot-eval --policy.path=$O/checkpoints/last/pretrained_model --env.type=metaworld_pointcloud --env.task=handle-pull-v3 --env.obs_type=clouds --env.action_reference=mocap --eval.n_episodes=50 --eval.batch_size=1 --policy.device=cpu --seed=100000 --output_dir=$E --policy.contact_tracking=false > <runs>/hp/eval_mocap_s1_notrack.log 2>&1
log "mocap s1 eval notrack end rc=$? $(python3 -c "import json;print(json.load(open('$E/eval_info.json'))['overall']['pc_success'])" 2>&1)"
