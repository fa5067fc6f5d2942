# grasp-dapg.yml on the five-finger hand (issue 33: FiveFinger Grasp with and without the FM2 features, any
# IQM, reported as it comes): PPO on FiveFingerGraspDense-v2 started from behaviour cloning of the FM2 expert's
# DART demonstrations (100 episodes, noise 0.1, the expert's own wait), at the three-finger hand's settings,
# untuned for the larger action and observation spaces; five training seeds each, 61,440 environment steps a
# trial (the demonstrations' steps not counted):
#   fm2gym sweep baselines/sweeps/fivefinger-grasp-dapg.yml --out docs/results/sweeps
name: fivefinger-grasp-dapg
algo: ppo
env: fm2gym/FiveFingerGraspDense-v2
features: [fm2, none]
seed: [0, 1, 2, 3, 4]
n_timesteps: 61440
eval_episodes: 30
eval_freq: 20480
curve_episodes: 10
settings:
  dapgdart100gentle:
    dapg: {demos: 100, noise: 0.1}
    learning_rate: !!float 3e-5
    policy_kwargs: "dict(net_arch=[256, 256], log_std_init=-2)"
