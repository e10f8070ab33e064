"""Simulated worlds: map building, the scenario generator for the suites, and pictures of scenarios."""
