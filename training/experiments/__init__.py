"""`mg eval ...`: one module per experiment (its jobs, rows and figures)."""
