"""`mg/CageReach-v0`: the 7-DoF arm reaches a target through obstacle spheres (thesis Sec. 4.5.2).

* ``env``: `CageReachEnv`.
* ``scenes``: the scene format (bundled names, dicts, JSON files) and its validation.
* ``scene_generator``: writes the six bundled scenes to `assets/cage_scenes/`.
"""
