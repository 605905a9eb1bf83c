"""`mg bench ...`: the benchmarks (env steps, CEP steps, field queries, grasp sampling, a peer env)."""
