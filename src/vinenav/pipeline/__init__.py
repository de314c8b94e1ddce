"""Composition of stages: with the CLI, the only place that ties io, algorithms and report."""
