"""Procedural glassware (bottle, cup, mug), canonical frames, shape priors, collision hulls.

    from assets import make_asset, load_prior
    cup = make_asset("cup", "test", 3)      # a pure function of (category, split, index)
    cup.extents, cup.nocs_scale, cup.vertices
"""
from assets.categories import CATEGORIES, DEFAULT_COUNTS, SPLITS, SYMMETRIC, check_category
from assets.collision import CollisionMesh, VhacdParams, collision_mesh
from assets.external import MeshFileError, load_mesh_asset
from assets.instance import GlassAsset, make_asset
from assets.pointsets import model_points_nocs
from assets.priors import load_prior

__all__ = [
    "CATEGORIES", "DEFAULT_COUNTS", "SPLITS", "SYMMETRIC", "check_category",
    "GlassAsset", "make_asset", "load_prior", "model_points_nocs",
    "CollisionMesh", "VhacdParams", "collision_mesh", "MeshFileError", "load_mesh_asset",
]
