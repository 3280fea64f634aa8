"""Metrics, the results record format, scoring, the benchmark command and its reports."""
