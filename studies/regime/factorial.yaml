# The regime study's arm F (studies/regime/PROTOCOL.md): a factorial on the strict reading of the
# paper (the headline study's arm B) at 50 episodes and 3 seeds: obs_pose x policy_reg x
# critic_reads_obs on PER-CMADDPG, obs_pose x policy_reg on MADDPG (its MLP critic reads every
# observation already). Screening only: every policy is scored on 20 validation episodes, never on
# the test seeds; the cell that learns with the fewest keys set is then confirmed (confirm.yaml).
# An overlay: read only on top of studies/regime/config.yaml.
name: regime_factorial
overlay_of: regime
methods: [per_cmaddpg, maddpg, lawnmower, random]
train_seeds: [0, 1, 2]
evaluate_on: validation   # the choice must never see the test seeds
evaluate_best: false
sweep_learners: []
sweeps:
  n_agents: [6]
  auv_speed: [2.0]
  sonar_radius: [200.0]
scenario:                   # the strict reading: each key's textual support in PROTOCOL.md, section 2
  sensor_model: exponential
  obs_pose: false
  start_margin: 0.0
  w_collision: 5.0
  w_boundary: 5.0
learner:
  episodes: 50
  eval_interval: 5
  noise_std: 0.1
  noise_final: 1.0
  critic_reads_obs: false
  policy_reg: 0.0
  grad_clip: 0.0
  lr_final: 1.0
  policy_average: 0.0
# the cells: per_cmaddpg and maddpg themselves are the strict reading (p0 r0 c0, p0 r0); each variant sets
# p: obs_pose, r: policy_reg 1e-2, c: critic_reads_obs over it (1: set, 0: as the strict reading)
ablations:
  - {name: per_cmaddpg_p1_r0_c0, method: per_cmaddpg, env: {obs_pose: true}}
  - {name: per_cmaddpg_p0_r1_c0, method: per_cmaddpg, learner: {policy_reg: 0.01}}
  - {name: per_cmaddpg_p0_r0_c1, method: per_cmaddpg, learner: {critic_reads_obs: true}}
  - {name: per_cmaddpg_p1_r1_c0, method: per_cmaddpg, env: {obs_pose: true}, learner: {policy_reg: 0.01}}
  - {name: per_cmaddpg_p1_r0_c1, method: per_cmaddpg, env: {obs_pose: true}, learner: {critic_reads_obs: true}}
  - {name: per_cmaddpg_p0_r1_c1, method: per_cmaddpg, learner: {policy_reg: 0.01, critic_reads_obs: true}}
  - {name: per_cmaddpg_p1_r1_c1, method: per_cmaddpg, env: {obs_pose: true}, learner: {policy_reg: 0.01, critic_reads_obs: true}}
  - {name: maddpg_p1_r0, method: maddpg, env: {obs_pose: true}}
  - {name: maddpg_p0_r1, method: maddpg, learner: {policy_reg: 0.01}}
  - {name: maddpg_p1_r1, method: maddpg, env: {obs_pose: true}, learner: {policy_reg: 0.01}}
