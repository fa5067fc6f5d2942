# PPO on ApproachDense-v2 in the shelf layout (issue 34: where FM2 earns its keep) at baselines/hyperparams/ppo.yml's
# settings, with and without the FM2 features, five training seeds each, 500,000 steps a trial, as
# approach-dense-v2.yml on the table. The shelf's approach runs 146 plan steps (median), so its episodes get
# 1.6x the id's 150 (fm2gym.layouts.EPISODE_SCALE):
#   fm2gym sweep baselines/sweeps/approach-dense-shelf.yml --out docs/results/sweeps
name: approach-dense-shelf
algo: ppo
env: fm2gym/ApproachDense-v2
features: [fm2, none]
seed: [0, 1, 2, 3, 4]
n_timesteps: 500000
eval_episodes: 30
eval_freq: 50000
curve_episodes: 10
hyperparams: {env_kwargs: {layout: shelf, max_episode_steps: 240}}
