"""Structured policies: the arm layer the controllers share (`arm`), Composable Energy Policies
(`cep`), their RMP and APF baselines (`baselines`), stable vector fields (`iflow`), and the
wrappers that make a structured policy's parameters an agent's action (`wrappers`)."""
