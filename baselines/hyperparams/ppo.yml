# PPO for fm2gym, in rl-baselines3-zoo's format: 4 environments, observation and reward normalisation.
# 256-256 networks and 10 epochs an update: on GraspDense-v1 their periodic success reached IQM 0.8 after 25 min of
# training, against 29 with 64-64 networks and 34 with 5 epochs (docs/results/sweeps/grasp-hp, 5 seeds each).
fm2gym/Approach-v0: &ppo
  n_timesteps: !!float 1e5
  policy: 'MultiInputPolicy'
  n_envs: 4
  normalize: true
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=[256, 256])"

fm2gym/ApproachDense-v0:
  <<: *ppo

fm2gym/Grasp-v0:
  <<: *ppo

fm2gym/GraspDense-v0:
  <<: *ppo

fm2gym/ApproachGrasp-v0:
  <<: *ppo
  n_timesteps: !!float 3e5

fm2gym/ApproachGraspDense-v0:
  <<: *ppo
  n_timesteps: !!float 3e5

# The v1 ids (rewards that agree with success, envs/grasp_env.py's Versions): the same settings.
fm2gym/Approach-v1:
  <<: *ppo

fm2gym/ApproachDense-v1:
  <<: *ppo

fm2gym/Grasp-v1:
  <<: *ppo

fm2gym/GraspDense-v1:  # the grasp sweeps' budget (docs/results/sweeps/grasp-features)
  <<: *ppo
  n_timesteps: !!float 5e5

fm2gym/ApproachGrasp-v1:
  <<: *ppo
  n_timesteps: !!float 3e5

fm2gym/ApproachGraspDense-v1:
  <<: *ppo
  n_timesteps: !!float 3e5

# The v2 ids (the palm's arrival time leads to the pre-grasp pose, envs/grasp_env.py's Versions): the same.
fm2gym/Approach-v2:
  <<: *ppo

fm2gym/ApproachDense-v2:
  <<: *ppo

fm2gym/ApproachGrasp-v2:
  <<: *ppo
  n_timesteps: !!float 3e5

fm2gym/ApproachGraspDense-v2:
  <<: *ppo
  n_timesteps: !!float 3e5

# The five-finger hand's ids (FiveFinger<id>): their three-finger twins' settings, untuned for the larger
# action and observation spaces; a starting point.
fm2gym/FiveFingerApproach-v0:
  <<: *ppo

fm2gym/FiveFingerApproachDense-v0:
  <<: *ppo

fm2gym/FiveFingerGrasp-v0:
  <<: *ppo

fm2gym/FiveFingerGraspDense-v0:
  <<: *ppo

fm2gym/FiveFingerApproachGrasp-v0:
  <<: *ppo
  n_timesteps: !!float 3e5

fm2gym/FiveFingerApproachGraspDense-v0:
  <<: *ppo
  n_timesteps: !!float 3e5

fm2gym/FiveFingerApproach-v1:
  <<: *ppo

fm2gym/FiveFingerApproachDense-v1:
  <<: *ppo

fm2gym/FiveFingerGrasp-v1:
  <<: *ppo

fm2gym/FiveFingerGraspDense-v1:
  <<: *ppo
  n_timesteps: !!float 5e5

fm2gym/FiveFingerApproachGrasp-v1:
  <<: *ppo
  n_timesteps: !!float 3e5

fm2gym/FiveFingerApproachGraspDense-v1:
  <<: *ppo
  n_timesteps: !!float 3e5

fm2gym/FiveFingerApproach-v2:
  <<: *ppo

fm2gym/FiveFingerApproachDense-v2:
  <<: *ppo

fm2gym/FiveFingerApproachGrasp-v2:
  <<: *ppo
  n_timesteps: !!float 3e5

fm2gym/FiveFingerApproachGraspDense-v2:
  <<: *ppo
  n_timesteps: !!float 3e5

# The newest versions (Grasp v2: a jittered start and 4 mm contacts; ApproachGrasp v3: rewards that pay
# for the lift; envs/grasp_env.py's Versions): their previous versions' settings, untuned for the change.
fm2gym/Grasp-v2:
  <<: *ppo

fm2gym/GraspDense-v2:
  <<: *ppo
  n_timesteps: !!float 5e5

fm2gym/ApproachGrasp-v3:
  <<: *ppo
  n_timesteps: !!float 3e5

fm2gym/ApproachGraspDense-v3:
  <<: *ppo
  n_timesteps: !!float 3e5

fm2gym/FiveFingerGrasp-v2:
  <<: *ppo

fm2gym/FiveFingerGraspDense-v2:
  <<: *ppo
  n_timesteps: !!float 5e5

fm2gym/FiveFingerApproachGrasp-v3:
  <<: *ppo
  n_timesteps: !!float 3e5

fm2gym/FiveFingerApproachGraspDense-v3:
  <<: *ppo
  n_timesteps: !!float 3e5
