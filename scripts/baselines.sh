#!/usr/bin/env bash
# The single-seed v0 runs of docs/results/{approach,grasp,approachgrasp}.md, exactly as they were made (2 CPU
# cores; the training runs went side by side in the background, about an hour and a half in all), kept as the
# record of what did not learn; the README's results now come from the sweeps (baselines/sweeps/).
# Usage: bash scripts/baselines.sh
set -euo pipefail
PY=${PY:-.venv/bin/python}
mkdir -p runs/logs

# 1. TQC + HER on Grasp-v0 and PPO on ApproachDense-v0, each with and without the FM2 features.
for f in fm2 none; do
  $PY -m fm2gym.baselines.train --algo tqc --env fm2gym/Grasp-v0 --features $f --seed 0 \
    --eval-freq 2500 --eval-episodes 10 --checkpoint-freq 5000 > runs/logs/tqc_grasp_$f.log 2>&1 &
  $PY -m fm2gym.baselines.train --algo ppo --env fm2gym/ApproachDense-v0 --features $f --seed 0 \
    --n-timesteps 50000 --eval-freq 5000 --eval-episodes 10 --checkpoint-freq 10000 > runs/logs/ppo_approach_$f.log 2>&1 &
done
wait
# ... then 100,000 more PPO steps each, resumed into the same runs (150k in all).
for f in fm2 none; do
  $PY -m fm2gym.baselines.train --algo ppo --env fm2gym/ApproachDense-v0 --features $f --seed 0 \
    --n-timesteps 100000 --eval-freq 5000 --eval-episodes 10 --checkpoint-freq 10000 \
    --resume runs/train/ppo_ApproachDense-v0_${f}_s0/model.zip > runs/logs/ppo_approach_${f}_resume.log 2>&1 &
done
# ... and seeds 1 and 2 of each, 150,000 steps straight.
for f in fm2 none; do for seed in 1 2; do
  $PY -m fm2gym.baselines.train --algo ppo --env fm2gym/ApproachDense-v0 --features $f --seed $seed \
    --n-timesteps 150000 --eval-freq 5000 --eval-episodes 10 --checkpoint-freq 25000 > runs/logs/ppo_approach_${f}_s$seed.log 2>&1 &
done; done

# 2. Expert demonstrations of ApproachGrasp-v0 (seeds 0-59), one dataset per observation kind, and BC on each.
for f in fm2 none; do
  .venv/bin/fm2gym collect --env fm2gym/ApproachGrasp-v0 --episodes 60 --features $f --out runs/datasets \
    --dataset-id fm2gym/approachgrasp-$f/expert-v0
  $PY -m fm2gym.baselines.bc --dataset-dir runs/datasets --dataset-id fm2gym/approachgrasp-$f/expert-v0 \
    --epochs 50 --out runs/bc/bc_ApproachGrasp-v0_$f.pt
done

# 3. TQC + HER on Grasp-v0 with 30 expert episodes (seeds 0-29) seeded into its replay buffer.
.venv/bin/fm2gym collect --env fm2gym/Grasp-v0 --episodes 30 --out runs/datasets_grasp
$PY -m fm2gym.baselines.train --algo tqc --env fm2gym/Grasp-v0 --features fm2 --seed 0 --demos runs/datasets_grasp \
  --name tqc_Grasp-v0_fm2_demos_s0 --n-timesteps 15000 --eval-freq 2500 --eval-episodes 10 --checkpoint-freq 5000 \
  > runs/logs/tqc_grasp_demos.log 2>&1
wait

# 4. Every agent beside the expert and random actions on the same held-out seeds (1000 onwards).
$PY -m fm2gym.baselines.evaluate --env fm2gym/Grasp-v0 --episodes 30 --agent expert --agent random \
  --agent runs/train/tqc_Grasp-v0_fm2_s0/model.zip --agent runs/train/tqc_Grasp-v0_none_s0/model.zip \
  --agent runs/train/tqc_Grasp-v0_fm2_demos_s0/model.zip \
  --curves runs/train/tqc_Grasp-v0_fm2_s0 runs/train/tqc_Grasp-v0_none_s0 runs/train/tqc_Grasp-v0_fm2_demos_s0 \
  --out runs/eval/grasp
$PY -m fm2gym.baselines.evaluate --env fm2gym/ApproachDense-v0 --episodes 30 --agent expert --agent random \
  --agent runs/train/ppo_ApproachDense-v0_fm2_s0/model.zip --agent runs/train/ppo_ApproachDense-v0_none_s0/model.zip \
  --agent runs/train/ppo_ApproachDense-v0_fm2_s1/model.zip --agent runs/train/ppo_ApproachDense-v0_none_s1/model.zip \
  --agent runs/train/ppo_ApproachDense-v0_fm2_s2/model.zip --agent runs/train/ppo_ApproachDense-v0_none_s2/model.zip \
  --curves runs/train/ppo_ApproachDense-v0_{fm2,none}_s{0,1,2} --out runs/eval/approach
$PY -m fm2gym.baselines.evaluate --env fm2gym/ApproachGrasp-v0 --episodes 30 --agent expert --agent random \
  --agent runs/bc/bc_ApproachGrasp-v0_fm2.pt --agent runs/bc/bc_ApproachGrasp-v0_none.pt --out runs/eval/approachgrasp
