#!/usr/bin/env bash
# Handle-pull checkpoints (trained on main) evaluated on branch band, tracking ON, Sawyer band via explicit flags.
cd <repo>
export PYTHONPATH=<repo>:<repo>/envs MUJOCO_GL=egl OMP_NUM_THREADS=1
log() { echo "$(date -u +%FT%TZ) $* (load $(cut -d' ' -f1-3 /proc/loadavg))" >> <runs>/band/times.log; }
for s in ${SEEDS:-0}; do
  C=<runs>/hp/train/mw_handle-pull-v3_smooth_mocap_s$s/checkpoints/last/pretrained_model
  log "eval s$s start"
  .venv/bin/lerobot-eval --policy.path=$C --env.type=metaworld_pointcloud --env.task=handle-pull-v3 \
    --env.obs_type=clouds --env.action_reference=mocap --policy.tracking_empty_width=0.031 \
    --policy.tracking_grasp_width=0.035 --eval.n_episodes=50 --eval.batch_size=1 --policy.device=cpu \
    --seed=100000 --output_dir=<runs>/band/eval_hp_s$s > <runs>/band/eval_hp_s$s.log 2>&1
  log "eval s$s end rc=$? $(grep -o "'pc_success': [0-9.]*" <runs>/band/eval_hp_s$s.log | tail -1)"
done
