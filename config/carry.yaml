# Carry a budget row across sessions: an overlay on the row's own configs that takes every run
# its committed report (reports/reference/<name>/) holds in full from there, so only the rest
# is trained; the report is written to reports/<name>/ as usual (analysis.budget_runs):
#
#   snakemake --cores 2 --configfile config/budget.yaml config/budget_lr_avg.yaml config/carry.yaml
#
# then copy reports/<name>/ over reports/reference/<name>/ and commit it.
carry: ["reports/reference/{name}"]
