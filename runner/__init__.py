"""Train and evaluate commands on top of the task, the learners and the baselines."""
