"""Speed studies: StereoPose's network and solver, the rivals' training steps, scoring, grasping."""
