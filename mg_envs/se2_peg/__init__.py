"""`mg/SE2Peg-v0`: the 5-DoF planar arm puts a peg into a hole in a wall (thesis Sec. 3.4.2).

* ``scene``: the geometry (peg, wall, hole), the insertion pose, the clearance checker.
* ``env``: `SE2PegEnv` and its start sampler.
* ``planning``: RRT-Connect (OMPL) with shortcutting, smoothing and time parameterisation.
* ``demos``: the cached set of RRT-Connect demonstrations.
"""
