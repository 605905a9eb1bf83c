"""Composable Energy Policies (thesis Ch. 4): energy leaves (`leaves`), their product of
experts (`composition`), and the reaching controller and its policy factory (`reach`); the
task maps are `mg_policies.arm`'s and the sampling optimiser `mg_policies.common.sampling`."""
