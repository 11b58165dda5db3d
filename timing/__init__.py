"""Deployment timing: a flight computer's tasks, its one-core scheduler and what it costs."""
