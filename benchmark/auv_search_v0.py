"""``auv_search_v0``: superseded by :mod:`benchmark.auv_search_v2` (see its docstring for what
changed, and the keys that give v0's task).

Importing this module raises, as PettingZoo's deprecated environment versions do, so that
no result is silently produced by another version's behaviour than the one it names.
"""

raise ImportError(
    "auv_search_v0 is superseded by auv_search_v2 (pose planes, start margin, constant sonar, penalty weights, "
    "targets reflecting off the edges only: see benchmark.auv_search_v2's docstring); v0's task is "
    "auv_search_v2.parallel_env(obs_pose=False, start_margin=0.0, sensor_model='exponential', w_collision=5.0, "
    "w_boundary=5.0, target_reflection='rounding')"
)
