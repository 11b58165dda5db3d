"""Calibration of the cost model: C code on an emulated Cortex-M, instruction counts, a fit."""
