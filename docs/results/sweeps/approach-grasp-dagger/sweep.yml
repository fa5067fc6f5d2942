name: approach-grasp-dagger
algo: dagger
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
  demos: 25
  epochs: 50
  rounds: 8
  episodes: 20
  beta: 0.5
