"""Calibration and the fidelity study against the paper."""
