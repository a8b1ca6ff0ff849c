"""Aggregation, statistics, tables, figures and the report. Reads result files only."""
