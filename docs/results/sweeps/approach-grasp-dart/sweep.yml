name: approach-grasp-dart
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
settings:
  dart100:
    demos: 100
    epochs: 50
    noise: 0.1
    settle: 0
