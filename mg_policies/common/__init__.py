"""What more than one policy family needs: the macro-step wrapper base (`macro_step`), the
sampling optimisers CEM / RWR (`sampling`) and Langevin samplers on Euclidean space and Lie
groups (`langevin`), Lipschitz-bounded networks (`lipschitz`), and checkpoint files
(`checkpoints`)."""
