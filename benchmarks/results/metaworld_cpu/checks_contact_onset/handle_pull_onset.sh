#!/usr/bin/env bash
# handle-pull with the onset contact label (branch hp, b763521), seed 0
cd <repo>
export MUJOCO_GL=egl OMP_NUM_THREADS=1 PYTHONPATH=<repo>:<repo>/envs
B=<repo>/.venv/bin
D=<runs>/data/mw_handle-pull-v3_onset
O=<runs>/train/mw_handle-pull-v3_onset_s0
E=<runs>/eval/mw_handle-pull-v3_onset_s0
log() { echo "$(date -u +%FT%TZ) $*" >> <runs>/times.log; }
log "hp onset record start"
$B/lerobot-door-record --env.type=metaworld_pointcloud --env.task=handle-pull-v3 --num_episodes=40 --repo_id=local/mw_handle-pull-v3_onset --root=$D --num_workers=1 > <runs>/rec_hp_onset.log 2>&1
log "hp onset record end rc=$?"
log "hp onset train start"
$B/lerobot-train --config_path=configs/objectcentric_act_cpu.json --policy.object_frame=object --dataset.repo_id=local/mw_handle-pull-v3_onset --dataset.root=$D --seed=0 --output_dir=$O > <runs>/train_hp_onset_s0.log 2>&1
log "hp onset train end rc=$?"
$B/python benchmarks/handle_pull_diag.py policy $O/checkpoints/last/pretrained_model /tmp/hp_o.npz --xy 0 0.85 --seeds 0 1 2 > <runs>/diag_hp_onset.log 2>&1
log "hp onset eval start"
$B/lerobot-eval --policy.path=$O/checkpoints/last/pretrained_model --env.type=metaworld_pointcloud --env.task=handle-pull-v3 --env.obs_type=clouds --eval.n_episodes=50 --eval.batch_size=1 --policy.device=cpu --seed=100000 --output_dir=$E > <runs>/eval_hp_onset_s0.log 2>&1
log "hp onset eval end rc=$? $(python3 -c "import json;print(json.load(open('$E/eval_info.json'))['overall']['pc_success'])" 2>&1)"
