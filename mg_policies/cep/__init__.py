"""Composable Energy Policies (thesis Ch. 4): energy leaves (`leaves`), their product of
experts (`composition`), the sampling optimiser (`optimizer`) and the reaching controller and
its policy factory (`reach`); the task maps are `mg_policies.arm`'s."""
