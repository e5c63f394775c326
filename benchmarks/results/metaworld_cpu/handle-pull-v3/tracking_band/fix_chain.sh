#!/usr/bin/env bash
# The tracker fix (confident mean only where held, per-step estimate where followed), branch band: one eval at a time.
cd <repo>
export PYTHONPATH=<repo>:<repo>/envs MUJOCO_GL=egl OMP_NUM_THREADS=1
R=<runs>/band
log() { echo "$(date -u +%FT%TZ) $* (load $(cut -d' ' -f1-3 /proc/loadavg))" >> $R/times.log; }
ev() {  # name, args...
  local name=$1; shift
  log "fix $name start"
  .venv/bin/lerobot-eval "$@" --policy.device=cpu --seed=100000 --output_dir=$R/$name > $R/$name.log 2>&1
  log "fix $name end rc=$? $(grep -o "'pc_success': [0-9.]*" $R/$name.log | tail -1)"
}
hp() {
  ev eval_hp_fix_s$1 --policy.path=<runs>/hp/train/mw_handle-pull-v3_smooth_mocap_s$1/checkpoints/last/pretrained_model \
    --env.type=metaworld_pointcloud --env.task=handle-pull-v3 --env.obs_type=clouds --env.action_reference=mocap \
    --policy.tracking_empty_width=0.031 --policy.tracking_grasp_width=0.035 --eval.n_episodes=50 --eval.batch_size=1
}
MASK=<runs>/quickstart/seed0/checkpoints/003000/pretrained_model
CROP=<runs>/bench_crop/train/objectcentric_act/seed0/checkpoints/003000/pretrained_model
ARC="--env.variation=1 --env.camera_xyz=[-0.4794,-0.083,1.2]"
door() {  # name, ckpt, extra...
  local name=$1 ck=$2; shift 2
  ev $name --policy.path=$ck --env.type=door --env.obs_type=clouds --eval.n_episodes=20 --eval.batch_size=2 "$@"
}
hp 0
door door_fix_mask_arc-30 $MASK $ARC
door door_fix_mask_v2 $MASK --env.variation=2
door door_fix_mask_v4 $MASK --env.variation=4
NOISE="--env.cloud_source=crop --env.depth_noise=realsense_d435"
door door_fix_crop_arc-30 $CROP $ARC $NOISE
door door_fix_crop_v2 $CROP --env.variation=2 $NOISE
door door_fix_crop_v4 $CROP --env.variation=4 $NOISE
ev eval_dooropen_fix_s0 --policy.path=<runs>/train/mw_door-open-v3_onset_s0/checkpoints/last/pretrained_model \
  --env.type=metaworld_pointcloud --env.task=door-open-v3 --env.obs_type=clouds \
  --policy.tracking_empty_width=0.031 --policy.tracking_grasp_width=0.035 --eval.n_episodes=50 --eval.batch_size=1
hp 1
hp 2
log "fix chain done"
