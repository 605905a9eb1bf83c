"""`mg/SE3Pour-v0`: the 7-DoF arm pours 4 balls from a cup into a pot (thesis Sec. 3.4.3).

* ``scene``: the geometry (the cup held by its side, balls, table, pot) and ball counting.
* ``poses``: the pouring pose, the goal configuration and the start sets.
* ``events``: the force pulses of the disturbance scenario and the moving pot.
* ``env``: `SE3PourEnv`.
"""
