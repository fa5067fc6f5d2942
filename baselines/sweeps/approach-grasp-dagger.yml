# DAgger on ApproachGrasp-v3 (approach, grasp and lift; sparse reward) with the FM2 features, the FM2 expert as
# the teacher queried from the learner's own states (baselines/dagger.py): round 0 is behaviour cloning on 25
# expert episodes (the same as approach-grasp-bc.yml's demos25 trials of each seed), then 8 rounds of 20 episodes
# each, the expert's share of the actions taken halving each round; five training seeds, held-out evaluation on
# the sweep's seeds, the floors and the expert beside them (issue 33's DAgger against BC alone):
#   fm2gym sweep baselines/sweeps/approach-grasp-dagger.yml --out docs/results/sweeps
name: approach-grasp-dagger
algo: dagger
env: fm2gym/ApproachGrasp-v3
features: fm2
seed: [0, 1, 2, 3, 4]
eval_episodes: 30
hyperparams: {demos: 25, epochs: 50, rounds: 8, episodes: 20, beta: 0.5}
