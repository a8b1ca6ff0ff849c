# CI smoke config: every method, two scenarios plus one sensitivity point, a toy budget.
# `--configfile` is merged over config/config.yaml: nested dicts merge key by key and lists
# replace, so this file restates every key that config/config.yaml sets.
name: tiny
methods: [maddpg, cmaddpg, per_cmaddpg, per_maddpg, ps_ppo, lawnmower, formation, greedy, random]
train_seeds: [0, 1]
sweep_seeds: []     # every scenario trains train_seeds (config.yaml's sweep_seeds would merge in)
eval_episodes: 2
threads: 1
checkpoint_every: 1
batch_seeds: true     # one training job per learner x scenario: start-up dominates at this budget
gif: true
scenario:
  max_cycles: 40
sweep_learners: [per_cmaddpg]
sweeps:
  n_agents: [3, 6]
  auv_speed: [2.0]
  sonar_radius: [200.0]
learner:
  episodes: 2
  warmup_episodes: 1
  batch_size: 16
  buffer_capacity: 1000
  update_every: 4
  eval_interval: 1
ppo:
  episodes: 2
  n_steps: 40
  batch_size: 40
  n_epochs: 1
  eval_interval: 1
  eval_episodes: 1
sensitivity:
  methods: [greedy]
  sweeps:
    - {key: eta, values: [0.9]}
ablations:            # one variant, so CI covers the ablation path
  - {name: state_critic, method: per_cmaddpg, learner: {critic_reads_obs: false}}
plugins:              # a policy from outside the package, by file path (runner/plugins.py), a learned
                      # method from outside it (runner/plugin_training.py) and one of BenchMARL's
  - {name: spiral, policy: "tests/plugin_policy.py:SpiralPolicy"}
  - {name: hillclimb, train: "tests/plugin_learner.py:train", policy: "tests/plugin_learner.py:ConstantTurnPolicy"}
  - {name: benchmarl_mappo, benchmarl: mappo}
grid:                 # a 2 x 2 factorial grid, so CI covers the grid path
  n_agents: [3, 6]
  sonar_radius: [100.0, 200.0]
