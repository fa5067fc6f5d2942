# The whole task (approach, grasp and lift) on ApproachGraspDense-v3 with the FM2 features: PPO from scratch
# against PPO with 25 of the FM2 expert's episodes, DAPG-style (the policy's mean cloned first, then a decaying
# behaviour-cloning term: baselines/dapg.py), five training seeds each at the same budget of 2M environment
# steps (the demonstrations' steps not counted; each trial records them); held-out evaluation on the sweep's
# seeds, the floors and the expert beside them (issue 33's demonstration-augmented method against PPO from
# scratch). About 2.5-3 h a trial on one core here: plan several sessions; finished trials are skipped on a rerun.
#   fm2gym sweep baselines/sweeps/approach-grasp-dapg.yml --out docs/results/sweeps
name: approach-grasp-dapg
algo: ppo
env: fm2gym/ApproachGraspDense-v3
features: fm2
seed: [0, 1, 2, 3, 4]
n_timesteps: 2000000
eval_episodes: 30
eval_freq: 100000
curve_episodes: 10
settings:
  scratch: {}
  dapg25: {dapg: {demos: 25}}
