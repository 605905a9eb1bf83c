"""The SE(3) pouring task (thesis Sec. 3.4.3), to come as `mg/SE3Pour-v0`.

* ``scene``: the arm with a cup of 4 balls, a table and a pot; ball counts.
"""
