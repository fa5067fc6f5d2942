# approach-grasp-dart200.yml with the expert's own wait between its grasp and its lift (settle left at its 15
# steps): whether DART needs the shorter wait (docs/results/README.md, "The whole task"). About 10 min a trial on
# one core here:
#   fm2gym sweep baselines/sweeps/approach-grasp-dart200-wait.yml --out docs/results/sweeps
name: approach-grasp-dart200-wait
algo: bc
env: fm2gym/ApproachGrasp-v3
features: fm2
seed: [0, 1, 2, 3, 4]
eval_episodes: 30
settings:
  dart200wait: {demos: 200, epochs: 50, noise: 0.1}
