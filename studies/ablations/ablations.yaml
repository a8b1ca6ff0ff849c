# The ablation study: PER-CMADDPG on the default scenario against three variants,
# each one question a researcher asks of the paper's learner, same seeds, budget and test
# seeds; the report's "Ablations" section sets each against PER-CMADDPG, paired by seed.
#
#   snakemake --cores 2 --configfile studies/ablations/ablations.yaml      # reports/ablations/report.md
#
# `--configfile` merges over config/config.yaml (nested dicts key by key, lists replace), so
# this file restates every key config.yaml sets: no sweep scenario (centre values only), no
# sensitivity study; the lawnmower and random set the reference levels.
name: ablations
study: ablations
methods: [per_cmaddpg, lawnmower, random]
train_seeds: [0, 1, 2, 3, 4]
sweep_seeds: []     # every scenario trains train_seeds (config.yaml's sweep_seeds would merge in)
eval_episodes: 10
threads: 1
checkpoint_every: 5
batch_seeds: false
gif: false
scenario: {target_reflection: rounding}   # auv_search_v1's targets, as this study's committed runs had (benchmark.auv_search_v2)
sweep_learners: [per_cmaddpg]
sweeps:
  n_agents: [6]
  auv_speed: [2.0]
  sonar_radius: [200.0]
learner:
  episodes: 40
  warmup_episodes: 5
  batch_size: 128
  update_every: 5
  buffer_capacity: 100000
  eval_interval: 5
  eval_episodes: 5
  noise_final: 0.2      # the default config's schedule (config/config.yaml)
ppo:
  episodes: 1
sensitivity:
  methods: []
  sweeps: []
ablations:
  # does the pose help? the paper's observation: four maps, no pose planes
  - {name: no_pose, method: per_cmaddpg, env: {obs_pose: false}}
  # does the critic need every agent's observation? the global state alone (the paper's literal critic)
  - {name: state_critic, method: per_cmaddpg, learner: {critic_reads_obs: false}}
  # does the policy regulariser matter? openai/maddpg's weight, a tenth of ours
  - {name: weak_policy_reg, method: per_cmaddpg, learner: {policy_reg: 0.001}}
