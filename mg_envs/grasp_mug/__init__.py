"""Procedural mugs for the SE(3) diffusion grasp task (thesis Ch. 5)."""
