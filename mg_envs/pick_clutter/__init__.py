"""mg/PickClutter-v0 (thesis Sec. 5.5.2): the arm with the gripper picks a mug amidst floating
obstacles; seeded layouts and their MuJoCo scene."""
