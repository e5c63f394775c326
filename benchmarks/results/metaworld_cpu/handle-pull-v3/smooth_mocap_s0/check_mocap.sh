#!/usr/bin/env bash
# Training-placement check of the smooth-expert checkpoint (3 start poses, 300 steps), tracker settings A/B.
cd <repo>
export PYTHONPATH=<repo>:<repo>/envs MUJOCO_GL=egl OMP_NUM_THREADS=1
C=<runs>/hp/train/mw_handle-pull-v3_smooth_mocap_s0/checkpoints/last/pretrained_model
log() { echo "$(date -u +%FT%TZ) $* (load $(cut -d' ' -f1-3 /proc/loadavg))" >> <runs>/hp/times.log; }
for name in ${SETTINGS:-default notrack band}; do for st in "" "--record_starts"; do
  case $name in
    default) O="";;
    notrack) O="--override contact_tracking=false";;
    band) O="--override tracking_grasp_width=0.035 tracking_empty_width=0.031";;
  esac
  log "mocap check $name $st start"
  .venv/bin/python benchmarks/handle_pull_diag.py policy $C <runs>/hp/check_mocap_$name${st:+_starts}.npz --xy 0 0.85 --seeds 0 1 2 --steps 300 --action_reference mocap $st $O > <runs>/hp/check_mocap_$name${st:+_starts}.log 2>&1
  log "mocap check $name $st end rc=$? $(grep -c 'success True' <runs>/hp/check_mocap_$name${st:+_starts}.log)/3"
done; done
