"""What every arm controller shares: task maps and their Jacobians (`task_maps`), experts over
joint accelerations (`experts`), the reach problem with its admissible box (`reach`), and
operational-space control by resolved rates (`osc`)."""
