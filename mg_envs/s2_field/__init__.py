"""`mg/S2VectorField-v0`: a point on S² follows LASA-shaped motions to an attractor (thesis Sec. 3.4.1).

* ``env``: `S2VectorFieldEnv`.
* ``lasa``: the LASA handwriting data, planar and mapped onto S² (the demonstrations).
* ``sphere_scene``: the render-only MuJoCo scene of the sphere.
"""
