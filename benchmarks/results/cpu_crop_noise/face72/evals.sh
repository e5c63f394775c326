#!/usr/bin/env bash
# seed-0 crop+noise checkpoint (no retraining) at f477181 (jit + 72 face directions): v1-v4 and arc +30, 20 episodes, flags of <runs>/laneD.sh
cd <repo>
export MUJOCO_GL=egl OMP_NUM_THREADS=1 PYTHONPATH=<repo>:<repo>/envs
B=<repo>/.venv/bin
ev() { # name extra...
  local n=$1; shift
  local O=<runs>/val/eval/$n
  echo "$(date -u +%T) start $n load $(cut -d' ' -f1-3 /proc/loadavg)"
  $B/lerobot-eval --policy.path=<runs>/bench_crop/train/objectcentric_act/seed0/checkpoints/003000/pretrained_model --env.type=door --env.cloud_source=crop --env.depth_noise=realsense_d435 --env.obs_type=clouds --eval.n_episodes=20 --eval.batch_size=2 --seed=100000 --policy.device=cpu --output_dir=$O "$@" > <runs>/val/eval_$n.log 2>&1
  echo "$(date -u +%T) $n rc=$? $(python3 -c "import json;d=json.load(open('$O/eval_info.json'));print(d['overall']['pc_success'], d['overall']['eval_s'])" 2>&1)"
}
ev arc+30 --env.variation=1 --env.camera_xyz=[0.0206,-0.983,1.2]
for v in 1 2 3 4; do ev v$v --env.variation=$v; done
echo "$(date -u +%T) end"
