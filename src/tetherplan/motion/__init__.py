"""One arm's motion: validity evaluators, OMPL plugins, the planner registry, the search."""
