# TQC (sb3-contrib) for fm2gym, in rl-baselines3-zoo's format. The goal-conditioned ids use HER with the
# "future" strategy, as panda-gym's zoo entries do; the networks and batches are sized for a 2-core CPU.
fm2gym/Grasp-v0: &her
  n_timesteps: !!float 3e4
  policy: 'MultiInputPolicy'
  buffer_size: 300000
  batch_size: 256
  gamma: 0.95
  learning_rate: !!float 1e-3
  tau: 0.05
  learning_starts: 1000
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(goal_selection_strategy='future', n_sampled_goal=4, copy_info_dict=True)"
  policy_kwargs: "dict(net_arch=[256, 256], n_critics=2)"

fm2gym/GraspDense-v0:
  <<: *her

fm2gym/Approach-v0:
  <<: *her
  n_timesteps: !!float 5e4

fm2gym/ApproachDense-v0:
  <<: *her
  n_timesteps: !!float 5e4

fm2gym/ApproachGrasp-v0:
  <<: *her
  n_timesteps: !!float 1e5

fm2gym/ApproachGraspDense-v0:
  <<: *her
  n_timesteps: !!float 1e5

# The v1 ids (rewards that agree with success, envs/grasp_env.py's Versions): the same settings.
fm2gym/Grasp-v1:
  <<: *her

fm2gym/GraspDense-v1:
  <<: *her

fm2gym/Approach-v1:
  <<: *her
  n_timesteps: !!float 5e4

fm2gym/ApproachDense-v1:
  <<: *her
  n_timesteps: !!float 5e4

fm2gym/ApproachGrasp-v1:
  <<: *her
  n_timesteps: !!float 1e5

fm2gym/ApproachGraspDense-v1:
  <<: *her
  n_timesteps: !!float 1e5

# The v2 ids (the palm's arrival time leads to the pre-grasp pose): the same.
fm2gym/Approach-v2:
  <<: *her
  n_timesteps: !!float 5e4

fm2gym/ApproachDense-v2:
  <<: *her
  n_timesteps: !!float 5e4

fm2gym/ApproachGrasp-v2:
  <<: *her
  n_timesteps: !!float 1e5

fm2gym/ApproachGraspDense-v2:
  <<: *her
  n_timesteps: !!float 1e5

# The five-finger hand's ids (FiveFinger<id>): their three-finger twins' settings, untuned for the larger
# action and observation spaces; a starting point.
fm2gym/FiveFingerGrasp-v0:
  <<: *her

fm2gym/FiveFingerGraspDense-v0:
  <<: *her

fm2gym/FiveFingerApproach-v0:
  <<: *her
  n_timesteps: !!float 5e4

fm2gym/FiveFingerApproachDense-v0:
  <<: *her
  n_timesteps: !!float 5e4

fm2gym/FiveFingerApproachGrasp-v0:
  <<: *her
  n_timesteps: !!float 1e5

fm2gym/FiveFingerApproachGraspDense-v0:
  <<: *her
  n_timesteps: !!float 1e5

fm2gym/FiveFingerGrasp-v1:
  <<: *her

fm2gym/FiveFingerGraspDense-v1:
  <<: *her

fm2gym/FiveFingerApproach-v1:
  <<: *her
  n_timesteps: !!float 5e4

fm2gym/FiveFingerApproachDense-v1:
  <<: *her
  n_timesteps: !!float 5e4

fm2gym/FiveFingerApproachGrasp-v1:
  <<: *her
  n_timesteps: !!float 1e5

fm2gym/FiveFingerApproachGraspDense-v1:
  <<: *her
  n_timesteps: !!float 1e5

fm2gym/FiveFingerApproach-v2:
  <<: *her
  n_timesteps: !!float 5e4

fm2gym/FiveFingerApproachDense-v2:
  <<: *her
  n_timesteps: !!float 5e4

fm2gym/FiveFingerApproachGrasp-v2:
  <<: *her
  n_timesteps: !!float 1e5

fm2gym/FiveFingerApproachGraspDense-v2:
  <<: *her
  n_timesteps: !!float 1e5

# The newest versions (Grasp v2: a jittered start and 4 mm contacts; ApproachGrasp v3: rewards that pay
# for the lift; envs/grasp_env.py's Versions): their previous versions' settings, untuned for the change.
fm2gym/Grasp-v2:
  <<: *her

fm2gym/GraspDense-v2:
  <<: *her

fm2gym/ApproachGrasp-v3:
  <<: *her
  n_timesteps: !!float 1e5

fm2gym/ApproachGraspDense-v3:
  <<: *her
  n_timesteps: !!float 1e5

fm2gym/FiveFingerGrasp-v2:
  <<: *her

fm2gym/FiveFingerGraspDense-v2:
  <<: *her

fm2gym/FiveFingerApproachGrasp-v3:
  <<: *her
  n_timesteps: !!float 1e5

fm2gym/FiveFingerApproachGraspDense-v3:
  <<: *her
  n_timesteps: !!float 1e5
