"""The solver study counts the grasps that end unlike the first iteration count's."""
from studies.speed.trial_solver import summarize


def _row(success, steps, cpu=0.2, reason=None):
    return {"object": "cup-test-0", "grasp": 0, "success": success, "reason": reason, "steps": steps, "cpu_s": cpu}


def test_outcomes_and_trajectories_are_compared_with_the_first_count():
    summary = summarize({150: [_row(True, 480), _row(False, 300, reason="slipped_on_lift"), _row(True, 480)],
                         50: [_row(True, 480, 0.1), _row(True, 500, 0.1), _row(True, 520, 0.1)]})
    assert summary["150"]["outcome_changed"] == 0 and summary["150"]["trajectory_changed"] == 0
    assert summary["150"]["reasons"] == {"slipped_on_lift": 1} and summary["150"]["successes"] == 2
    assert summary["50"]["outcome_changed"] == 1 and summary["50"]["trajectory_changed"] == 2
    assert abs(summary["50"]["cpu_s_per_grasp"] - 0.1) < 1e-12
