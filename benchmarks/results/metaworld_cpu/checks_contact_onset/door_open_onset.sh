#!/usr/bin/env bash
# door-open with the onset contact label (integ = main + hp + perf2), seed 0
cd <repo>
export MUJOCO_GL=egl OMP_NUM_THREADS=1 PYTHONPATH=<repo>:<repo>/envs
B=<repo>/.venv/bin
T=door-open-v3
D=<runs>/data/mw_${T}_onset
O=<runs>/train/mw_${T}_onset_s0
E=<runs>/eval/mw_${T}_onset_s0
log() { echo "$(date -u +%FT%TZ) $*" >> <runs>/times.log; }
log "$T onset record start"
$B/lerobot-door-record --env.type=metaworld_pointcloud --env.task=$T --num_episodes=40 --repo_id=local/mw_${T}_onset --root=$D --num_workers=1 > <runs>/rec_${T}_onset.log 2>&1
log "$T onset record end rc=$?"
$B/lerobot-train --config_path=configs/objectcentric_act_cpu.json --policy.object_frame=object --dataset.repo_id=local/mw_${T}_onset --dataset.root=$D --seed=0 --output_dir=$O > <runs>/train_${T}_onset_s0.log 2>&1
log "$T onset train end rc=$?"
$B/lerobot-eval --policy.path=$O/checkpoints/last/pretrained_model --env.type=metaworld_pointcloud --env.task=$T --env.obs_type=clouds --eval.n_episodes=50 --eval.batch_size=1 --policy.device=cpu --seed=100000 --output_dir=$E > <runs>/eval_${T}_onset_s0.log 2>&1
log "$T onset eval end rc=$? $(python3 -c "import json;print(json.load(open('$E/eval_info.json'))['overall']['pc_success'])" 2>&1)"
