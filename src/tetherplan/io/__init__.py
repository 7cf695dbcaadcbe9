"""Reading and writing the model: plan files, task files, exports for robot controllers."""
