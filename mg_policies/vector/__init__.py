"""N structured-policy envs stepped in lockstep in one process, their structured policies
solved for all N in one call per inner step (`MacroStepWrapper.inner_actions`): as a
gymnasium `VectorEnv` (`make_batched`, in the style of `gymnasium.make_vec`) and as a
Stable-Baselines3 `VecEnv` (`BatchedDummyVecEnv`). Each env's rollout is the one its own
wrapper makes alone (`tests/mg_policies/test_vector.py`)."""

from mg_policies.vector.lockstep import Lockstep, lockstep_steps
from mg_policies.vector.vector_envs import BatchedDummyVecEnv, BatchedVectorEnv, make_batched

__all__ = ["BatchedDummyVecEnv", "BatchedVectorEnv", "Lockstep", "lockstep_steps", "make_batched"]
