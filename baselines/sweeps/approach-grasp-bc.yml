# Behaviour cloning of the FM2 expert on ApproachGrasp-v3 (approach, grasp and lift) from 25 and from 100 expert
# episodes, five training seeds each, each seed with demonstrations of its own (baselines/sweep_bc.py); held-out
# evaluation on the sweep's seeds like every RL trial (issue 33's "BC alone"):
#   fm2gym sweep baselines/sweeps/approach-grasp-bc.yml --out docs/results/sweeps
name: approach-grasp-bc
algo: bc
env: fm2gym/ApproachGrasp-v3
features: fm2
seed: [0, 1, 2, 3, 4]
eval_episodes: 30
hyperparams: {epochs: 50}
settings:
  demos25: {demos: 25}
  demos100: {demos: 100}
