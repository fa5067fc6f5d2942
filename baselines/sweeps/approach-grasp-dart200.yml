# Behaviour cloning on ApproachGrasp-v3 (approach, grasp and lift; sparse reward) with the FM2 features, from 200 of
# the FM2 expert's episodes collected DART-style (baselines/dart.py: its actions taken with Gaussian noise of 0.1,
# its own actions kept as the labels) by an expert that lifts as soon as its grip is set (settle: 0, where the
# expert's own waits 15 steps the observation does not show); the BC trials' demonstration seeds, five training
# seeds, held-out evaluation on the sweep's seeds, the floors and the expert beside them (issue 33). Chosen on
# the floors' tuning seeds (300000-300029, training seed 0; docs/results/README.md, "The whole task"); about
# 10 min a trial on one core here (approach-grasp-dart.yml: the same from 100 episodes):
#   fm2gym sweep baselines/sweeps/approach-grasp-dart200.yml --out docs/results/sweeps
name: approach-grasp-dart200
algo: bc
env: fm2gym/ApproachGrasp-v3
features: fm2
seed: [0, 1, 2, 3, 4]
eval_episodes: 30
settings:
  dart200: {demos: 200, epochs: 50, noise: 0.1, settle: 0}
