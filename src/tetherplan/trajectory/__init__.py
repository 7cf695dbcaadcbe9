"""Timed trajectories: time parameterization of a plan's motions and re-verification of the samples."""
