name: approach-grasp-dart200-wait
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
  dart200wait:
    demos: 200
    epochs: 50
    noise: 0.1
