# The paper's full budget (Table 2): 1000 episodes of 500 steps, 100 random warm-up
# episodes, batch 256, replay 5e5, an update of every agent at every step; every sweep
# and the sensitivity study over every method. Meant for a cluster:
#   snakemake --profile profiles/slurm --configfile config/paper.yaml
name: paper
methods: [maddpg, cmaddpg, per_cmaddpg, per_maddpg, ps_ppo, lawnmower, formation, greedy, random]
train_seeds: [0, 1, 2, 3, 4]
sweep_seeds: []     # every scenario trains train_seeds (config.yaml's sweep_seeds would merge in)
eval_episodes: 20
threads: 1            # two threads per process measured slower per core (perf/seeds.py)
checkpoint_every: 10   # a job over its runtime cap loses at most 10 episodes (about 70 min at 9 AUVs)
gif: true
scenario: {}
sweep_learners: [maddpg, cmaddpg, per_cmaddpg, per_maddpg, ps_ppo]
sweeps:
  n_agents: [3, 6, 9]
  auv_speed: [1.0, 2.0, 3.0]
  sonar_radius: [100.0, 200.0, 300.0]
learner:
  episodes: 1000
  warmup_episodes: 100
  batch_size: 256
  buffer_capacity: 500000
  update_every: 1
  eval_interval: 10
  noise_final: 0.2      # ours: exploration noise 0.5 -> 0.1 of the turn limit (the budget study, studies/budget/)
  lr_final: 0.1         # ours: learning rates 1e-3 -> 1e-4 over training (the budget study's second row, studies/budget/)
  policy_average: 0.00006  # ours: the deployed policy a moving average of the actor over about 33 episodes
                           # (16,700 updates at an update every step; the budget study's fifth row used 0.0003
                           # at an update every 5 steps, the same 33 episodes, and held every learner's bar:
                           # studies/budget/log-rows-4-5.md, "The fourth and fifth rows")
ppo:
  episodes: 1000
sensitivity:
  methods: [maddpg, cmaddpg, per_cmaddpg, per_maddpg, ps_ppo, lawnmower, formation, greedy, random]
  sweeps:
    - {key: eta, values: [0.9, 0.95, 0.99]}
    - {key: xi, values: [0.8, 0.95]}
    - {key: obs_size, values: [5, 9]}
    - {key: w_uncertainty, values: [0.5, 2.0]}
    - {key: w_exploration, values: [5.0, 20.0]}
    - {key: w_detection, values: [5.0, 20.0]}
    - {key: w_collision, values: [5.0]}
    - {key: w_boundary, values: [5.0]}
    - {key: start_margin, values: [0.0, 100.0]}
