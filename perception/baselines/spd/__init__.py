"""SPD-style RGB-D category-level estimator (shape prior deformation), its data and training."""
