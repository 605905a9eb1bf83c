"""The smallest arm task the base env's hooks allow, for tests of `ArmEnv` itself: the robot
starts at rest at `start` (all its joints), observes (q, qdot), earns nothing, never succeeds."""

import gymnasium as gym
import numpy as np

from mg_envs.core import ArmEnv


class JointStateTask(ArmEnv):
    def __init__(self, robot, model, start: np.ndarray, **arm_env):
        super().__init__(robot, model, **arm_env)
        self.start = np.asarray(start, dtype=float)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2 * robot.nv,), np.float64)

    def reset_model(self):
        self.set_robot_state(self.start)

    def _get_obs(self):
        return np.concatenate([self.q, self.qdot])

    def _get_reward(self, action):
        return 0.0, {}

    def evaluate(self):
        return {"success": False}
