#!/usr/bin/env bash
# crop_isolated_radius (branch arc, merged in integ): the crop+noise checkpoints, arc +30 and v1-v4, 20 episodes
cd <repo>
export MUJOCO_GL=egl OMP_NUM_THREADS=1 PYTHONPATH=<repo>:<repo>/envs
B=<repo>/.venv/bin
while pgrep -f bench_crop4.sh >/dev/null; do sleep 15; done
log() { echo "$(date -u +%FT%TZ) $*" >> <runs>/times.log; }
ev() { # name seed extra...
  local n=$1 s=$2; shift 2
  local O=<runs>/iso/seed$s/$n
  $B/lerobot-eval --policy.path=<runs>/bench_crop/train/objectcentric_act/seed$s/checkpoints/003000/pretrained_model --env.type=door --env.cloud_source=crop --env.depth_noise=realsense_d435 --env.obs_type=clouds --eval.n_episodes=20 --eval.batch_size=2 --seed=100000 --policy.device=cpu --output_dir=$O "$@" > <runs>/iso_${n}_s$s.log 2>&1
  log "iso $n seed $s rc=$? $(python3 -c "import json;print(json.load(open('$O/eval_info.json'))['overall']['pc_success'])" 2>&1)"
}
for s in 0 1 2 1000; do ev arc+30 $s --env.variation=1 --env.camera_xyz=[0.0206,-0.983,1.2]; done
for v in 1 2 3 4; do ev v$v 0 --env.variation=$v; done
log "laneD end"
