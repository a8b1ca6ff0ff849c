# The regime study's arm L (studies/regime/PROTOCOL.md): PER-CMADDPG against MADDPG toward the
# paper's regime: 100 random warm-up episodes and 600 episodes (Section 5.2, Algorithm 1), every
# schedule stretched to the horizon (noise and learning rates reach their final values at episode
# 600), 10 seeds, policies also kept at episode 400 (the paper's convergence of PER-CMADDPG). An
# overlay: read only on top of studies/regime/config.yaml.
name: regime_long
overlay_of: regime
methods: [per_cmaddpg, maddpg, lawnmower, formation, greedy, random]
train_seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
sweeps:
  n_agents: [6]
  auv_speed: [2.0]
  sonar_radius: [200.0]
snapshot_episodes: [400]
learner:
  episodes: 600
  warmup_episodes: 100
