"""`ResidualOSC`: the agent's action is a residual ψ added to a guiding policy's tip velocity,
tracked by operational-space control (thesis Eq. 4.37, the residual baseline of the
puck-hitting study).

The desired tip velocity is v* = ψ·`max_speed` + π_g(s), with π_g the velocity-level CEP of
`mg_policies.cep.puck.GuidingVelocityCEP` (a puck attractor and the table's hard energy on the
tip), and v* is tracked as by `DirectOSC`. The table energy bounds only π_g's share: the sum can
still drive the mallet into the table, which is what the study measures.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from mg_envs.core.validation import integer
from mg_policies.cep.puck import GuidingVelocityCEP, PuckEnergies
from mg_policies.common.sampling import OptimiserConfig
from mg_policies.wrappers.cep_velocity import require_puck_env
from mg_policies.wrappers.direct_osc import DirectOSC


class ResidualOSC(DirectOSC):
    """ψ plus a guiding CEP's tip velocity as the action of a `mg/PuckHit-v0` env.

    Args:
        env: a PuckHit env (wrapped or not).
        inner_steps, max_speed, tracking_gain: as `DirectOSC`; max_speed also bounds π_g's velocity.
        particles, steps, method: the guiding CEP's optimiser (see `OptimiserConfig` and
            `GuidingVelocityCEP` for the 3 steps).
        energies: `PuckEnergies` fields to override for the guiding CEP.
        seed: seed of the guiding CEP's sampler at the first reset; `reset(seed=s)` reseeds it.
    """

    def __init__(
        self,
        env: gym.Env,
        inner_steps: int = 10,
        max_speed: float = 1.0,
        tracking_gain: float = 50.0,
        particles: int = 50,
        steps: int = 3,
        method: str = "cem",
        energies: dict | None = None,
        seed: int = 0,
    ):
        require_puck_env(env, "ResidualOSC")
        integer("seed", seed)
        guide = dict(particles=particles, steps=steps, method=method, energies=energies, seed=seed)
        self._init_tracking(env, inner_steps, max_speed, tracking_gain, guide)
        self.guide = GuidingVelocityCEP(
            max_speed,
            energies=PuckEnergies(**(energies or {})),
            optimiser=OptimiserConfig(particles=particles, steps=steps, method=method),
            seed=seed,
        )

    def on_reset(self, seed: int | None) -> None:
        super().on_reset(seed)
        if seed is not None:
            self.guide.generator.manual_seed(seed)

    def tip_velocity_for(self, obs) -> np.ndarray:
        """v* = ψ·max_speed + π_g(s) (Eq. 4.37)."""
        state = obs["observation"]
        return self.velocity + self.guide.velocity(state[:3], state[3:6])
