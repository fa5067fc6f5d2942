name: approach-grasp-bc
algo: bc
env: fm2gym/ApproachGrasp-v3
features: fm2
seed:
- 0
- 1
- 2
- 3
- 4
eval_episodes: 30
hyperparams:
  epochs: 50
settings:
  demos25:
    demos: 25
  demos100:
    demos: 100
