# BenchMARL task config of auv_search_v2 (runner.benchmarl_task): every EnvConfig key at its default.
# BenchMARL and Hydra read it as their own tasks' YAML (AUVSearchTask.<TASK>.get_from_yaml(),
# `python -m benchmarl.run task=auv_search/auv_search` with the searchpath plugin of hydra_plugins/).
defaults:
  - auv_search_auv_search_config
  - _self_

n_agents: 6
n_targets: 6
area_width: 1000.0
area_height: 1000.0
grid_x: 10
grid_y: 10
auv_speed: 2.0
target_speed: 2.0
sonar_radius: 200.0
comm_radius: 500.0
safe_distance: 100.0
p_detect: 0.7
p_false: 0.3
sensor_model: constant
max_turn: 0.5235987755982988
dt: 1.0
max_cycles: 500
start_layout: bottom_edge
target_policy: evasive
target_wander: 0.2
target_turn_rate: 0.2617993877991494
target_separation: 100.0
target_reflection: edges
eta: 0.98
xi: 0.9
fusion_weight: 0.0
fleet_map: mean
q_clip: 20.0
obs_pose: true
start_margin: 50.0
obs_size: 7
w_uncertainty: 1.0
w_exploration: 10.0
w_detection: 10.0
w_collision: 1.0
w_boundary: 1.0
