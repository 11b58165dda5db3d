"""Deployment timing: the work a controller step does, what it costs on a flight computer."""
