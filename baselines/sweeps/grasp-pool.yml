# PPO on GraspDense-v2 with the FM2 features at baselines/hyperparams/ppo.yml's settings, trained on a new scene
# every episode and on a pool of 200 fixed scenes (the env's scene_pool, as Procgen's 200 training levels), five
# training seeds each, 500,000 steps a trial; both evaluated on the same held-out seeds, new scenes (issue 31:
# the pool's wall time per trial against its held-out success):
#   fm2gym sweep baselines/sweeps/grasp-pool.yml --out docs/results/sweeps
name: grasp-pool
algo: ppo
env: fm2gym/GraspDense-v2
features: fm2
seed: [0, 1, 2, 3, 4]
n_timesteps: 500000
eval_episodes: 30
eval_freq: 50000
curve_episodes: 10
settings:
  fresh: {}
  pool200: {env_kwargs: {scene_pool: 200}}
