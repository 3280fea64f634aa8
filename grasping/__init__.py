"""The floating parallel-jaw gripper, grasp execution and grasp planning from pose estimates.

    from physics.world import PhysicsWorld
    from grasping import GraspExecutor, plan_grasps, grasp_to_action

    world = PhysicsWorld()
    world.reset(assets, rng)                                   # drop and settle
    grasps = plan_grasps(estimate, obs.T_world_camera, others)  # camera-frame estimates, best first
    result = GraspExecutor(world).trial(grasp_to_action(grasps[0]))   # or .execute(...)
    result.success, result.object_index, result.reason

Modules: `config` (gripper, workspace, execution settings), `action` (the (8,) action and its
checks), `gripper` (the PyBullet hand), `execution` (one attempt and its failure reasons),
`templates` / `planner` / `filters` / `shapes` / `geometry` (planning). The oracle calibration
and the speed timer run through the benchmark: `eval.calibration`, `studies.speed.grasping_speed`.
"""
from grasping.action import make_action, parse_action
from grasping.config import MAX_OPENING, ExecutionConfig, GripperConfig, Workspace
from grasping.execution import FAILURE_REASONS, GraspExecutor, GraspResult, execute_grasp
from grasping.planner import Grasp, PlannerConfig, grasp_to_action, plan_grasps

__all__ = ["MAX_OPENING", "ExecutionConfig", "GripperConfig", "Workspace", "make_action", "parse_action",
           "FAILURE_REASONS", "GraspExecutor", "GraspResult", "execute_grasp",
           "Grasp", "PlannerConfig", "grasp_to_action", "plan_grasps"]
