"""What every arm controller shares: task maps and their Jacobians (`task_maps`), experts over
joint accelerations (`experts`), the reach problem with its admissible box (`reach`) and the
puck's scripted strike (`strike`). Operational-space control by resolved rates, which the envs'
own demonstration generators use too, is `mg_envs.core.osc`."""
