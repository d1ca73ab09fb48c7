"""Measurements of what the package costs, side by side in one run, printed as ratios (`tslip bench`)."""
