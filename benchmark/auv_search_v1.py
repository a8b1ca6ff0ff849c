"""``auv_search_v1``: superseded by :mod:`benchmark.auv_search_v2` (see its docstring for what
changed, and the key that gives v1's task).

Importing this module raises, as PettingZoo's deprecated environment versions do, so that
no result is silently produced by another version's behaviour than the one it names.
"""

raise ImportError(
    "auv_search_v1 is superseded by auv_search_v2 (targets reflect only off the edges they cross: see "
    "benchmark.auv_search_v2's docstring); v1's task is auv_search_v2.parallel_env(target_reflection='rounding')"
)
