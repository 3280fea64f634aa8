"""The PyBullet world: a table, glass objects dropped and settled, exact saved states.

    from physics.world import PhysicsWorld
    world = PhysicsWorld(); world.reset(assets, rng); state = world.save_state()

Below both `grasping` (which acts in the world) and `envs` (whose gym env composes the world, the
renderer and the grasp executor), so neither of those imports the other's internals in a cycle.
"""
