"""The floating parallel-jaw gripper, grasp execution and grasp planning from pose estimates."""
