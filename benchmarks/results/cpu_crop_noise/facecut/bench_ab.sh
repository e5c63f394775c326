#!/bin/bash
# Usage: bench_ab.sh LOG ROUNDS  -- main and facecut alternating, depth obs and --no-depth
log=$1; rounds=${2:-2}
for r in $(seq $rounds); do
  for flag in "" "--no-depth"; do
    for tree in main facecut; do
      echo "=== round $r tree $tree ($(git -C /work/$tree rev-parse --short HEAD)) flag '$flag' $(date -u +%FT%TZ) load: $(cut -d' ' -f1-3 /proc/loadavg)" >> $log
      (cd /work/$tree && PYTHONPATH=/work/$tree:/work/$tree/envs MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_sensing.py --episodes 3 --steps 60 $flag >> $log 2>&1)
      echo "--- end $(date -u +%FT%TZ) load: $(cut -d' ' -f1-3 /proc/loadavg)" >> $log
    done
  done
done
echo DONE >> $log
