"""`mg/PuckHit-v0`: the 7-DoF arm hits a puck into a target region (thesis Sec. 4.5.3).

* ``scene``: the mallet, the table, the puck and the target disc.
* ``env``: `PuckHitEnv`, its three rewards and the thesis's 18-D state.
"""
