"""Closed-loop evaluation: metrics of EVALUATION.md, benchmark runs, tables and reports."""
