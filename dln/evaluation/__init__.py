"""Evaluation: the referee's metrics, Table II runs and the paper's own figures."""
