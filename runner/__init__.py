"""Train and evaluate commands on top of the task, the learners and the baselines."""

from runner import numerics_setting as _numerics_setting

_numerics_setting.apply()  # before numpy and torch load (AUV_NUMERICS; runner/numerics_setting.py)
