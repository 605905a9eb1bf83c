"""Picking amidst clutter (thesis Sec. 5.4): the smooth trajectory prior, the trajectory costs
with a grasp energy, joint grasp-and-motion optimisation by Langevin, the joint-dif policy."""
