"""Geometric refinement: sketches to timed trajectories, and the TAMP loop around it."""
