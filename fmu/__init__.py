"""The quadrotor plant: a C Co-Simulation FMU (FMI 2.0 or 3.0, one model), its build, and a thin
Python wrapper."""
