#!/bin/bash
# The seed-0 crop + noise network (not retrained) on the facecut branch: variations 1-4 and the camera arc +30.
ckpt=/work/runs/bench_crop/train/objectcentric_act/seed0/checkpoints/003000/pretrained_model
cd /work/facecut
run() {  # name, extra args
  echo "=== $1 start $(date -u +%FT%TZ) load: $(cut -d' ' -f1-3 /proc/loadavg)"
  PYTHONPATH=/work/facecut:/work/facecut/envs MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/lerobot-eval --policy.path=$ckpt \
    --env.type=door --env.obs_type=clouds --env.cloud_source=crop --env.depth_noise=realsense_d435 \
    --eval.n_episodes=20 --eval.batch_size=2 --seed=100000 --policy.device=cpu --output_dir=/work/runs/facecut/$1 "${@:2}" > /work/runs/facecut/$1.log 2>&1
  echo "=== $1 end $(date -u +%FT%TZ) rc=$? load: $(cut -d' ' -f1-3 /proc/loadavg)"
  grep -o "'pc_success': [0-9.]*" /work/runs/facecut/$1.log | tail -1
}
for v in 1 2 3 4; do run eval_v$v --env.variation=$v; done
run eval_arc30 --env.variation=1 "--env.camera_xyz=[0.0206,-0.983,1.2]"
echo DONE
