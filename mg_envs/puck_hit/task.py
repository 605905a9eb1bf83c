"""The declaration of `mg/PuckHit-v0` (`mg_envs.task`), with the thesis's RL hyperparameters."""

from mg_envs.task import Task

OFF_POLICY = {  # Tables A.4 (SAC) and A.5 (DDPG, TD3): 128-128 networks, lr 3e-4, critic batch 256
    "learning_rate": 3e-4,
    "batch_size": 256,
    "gamma": 0.99,
    "learning_starts": 10000,  # warm-up transitions
    "buffer_size": 200000,
    "train_freq": 1,
    "policy_kwargs": {"net_arch": [128, 128]},
}

TASK = Task(
    id="mg/PuckHit-v0",
    entry_point="mg_envs.puck_hit.env:PuckHitEnv",
    max_episode_steps=3000,  # 12 s at 250 Hz: 300 agent steps of 10 env steps (thesis Sec. 4.5.3)
    summary="7-DoF arm hits a puck into a target region on a table (rewards r1/r2/r3)",
    policies={"strike": "mg_policies.arm.strike:puck_strike_policy"},
    wrappers={
        "cep": "mg_policies.wrappers.cep_velocity:CEPVelocity",
        "direct-osc": "mg_policies.wrappers.direct_osc:DirectOSC",
        "residual-osc": "mg_policies.wrappers.residual_osc:ResidualOSC",
    },
    hyperparameters={
        # Table A.3; batch 60 rather than 64 divides the 600-step rollout (SB3 warns otherwise)
        "ppo": {
            "learning_rate": 3e-4,
            "n_steps": 600,
            "batch_size": 60,
            "gamma": 0.99,
            "clip_range": 0.1,
            "policy_kwargs": {"net_arch": {"pi": [128, 128], "vf": [128, 128]}},
        },
        "sac": {**OFF_POLICY, "target_entropy": -6.0},
        # the thesis gives no exploration noise for DDPG and TD3: Gaussian, 0.1 of the action range
        "td3": {**OFF_POLICY, "action_noise_std": 0.1},
        "ddpg": {**OFF_POLICY, "action_noise_std": 0.1},
        "torchrl-ppo": {
            "learning_rate": 3e-4,
            "n_steps": 600,
            "batch_size": 60,
            "gamma": 0.99,
            "clip_range": 0.1,
            "n_epochs": 10,
            "net_arch": [128, 128],
        },
    },
    experiments=("puck-rl",),
)
