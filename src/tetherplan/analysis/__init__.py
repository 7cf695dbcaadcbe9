"""After planning: independent verification, the benchmark runner, reports, OMPL logs."""
