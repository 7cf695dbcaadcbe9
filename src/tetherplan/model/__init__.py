"""The data every stage passes on: the task, dense paths, timed trajectories, segments and the plan."""
