"""The quadrotor plant: a C FMI 2.0 Co-Simulation FMU, its build, and a thin Python wrapper."""
