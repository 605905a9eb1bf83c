"""The RMP and APF baselines of CEP (thesis Sec. 4.1.1, Eqs. 4.2-4.6): reactive reaching
controllers over the same task maps as CEP (`mg_policies.arm`), in closed form."""

from mg_policies.baselines.apf import APFGains, APFReachController, apf_policy
from mg_policies.baselines.rmp import RMPGains, RMPReachController, gaussian_expert, resolve, rmp_policy

__all__ = [
    "APFGains",
    "APFReachController",
    "RMPGains",
    "RMPReachController",
    "apf_policy",
    "gaussian_expert",
    "resolve",
    "rmp_policy",
]
