"""N structured-policy envs stepped in lockstep in one process, their structured policies
solved for all N in one call per inner step (`MacroStepWrapper.inner_actions`): as a
gymnasium `VectorEnv` (`make_batched`, in the style of `gymnasium.make_vec`) and as a
Stable-Baselines3 `VecEnv` (`BatchedDummyVecEnv`); split over worker processes, each a batched
group (`SubprocBatchedVecEnv`), so that batching and several cores stack. Each env's rollout
is the one its own wrapper makes alone (`tests/mg_policies/test_vector.py`)."""

from mg_policies.vector.lockstep import Lockstep, lockstep_steps
from mg_policies.vector.subprocess import SubprocBatchedVecEnv
from mg_policies.vector.vector_envs import BatchedDummyVecEnv, BatchedVectorEnv, make_batched

__all__ = [
    "BatchedDummyVecEnv", "BatchedVectorEnv", "Lockstep", "SubprocBatchedVecEnv", "lockstep_steps", "make_batched",
]  # fmt: skip
