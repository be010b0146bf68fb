"""Evaluation: suppression metrics, paired controller comparison, tables, figures."""
