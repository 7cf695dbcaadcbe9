"""The regrasp planner: grasps, key poses, the regrasp graph, the motion sequence, the task planner."""
