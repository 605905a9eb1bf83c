"""The MJCF robots, collision spheres and bundled scenes, importable as `mg_envs.assets`.

pyproject.toml maps the package `mg_envs.assets` onto this folder (`package-dir`) and ships its
.xml/.json files as package data, so a wheel carries them to site-packages/mg_envs/assets while
the checkout keeps its one copy here. `mg_envs.robots.ASSETS` finds the folder through
`importlib.resources`, in an editable install (this folder) and in a wheel install alike.
"""
