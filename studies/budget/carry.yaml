# Carry a budget row across sessions: an overlay on the row's own configs that takes every run
# its committed report (studies/budget/historical_v1/<name>/) holds in full from there, so only the rest
# is trained; the report is written to reports/<name>/ as usual (analysis.budget_runs):
#
#   snakemake --cores 2 --configfile studies/budget/budget.yaml studies/budget/budget_lr_avg.yaml studies/budget/carry.yaml
#
# then copy reports/<name>/ over studies/budget/historical_v1/<name>/ and commit it.
overlay_of: budget
carry: ["studies/budget/historical_v1/{name}"]
