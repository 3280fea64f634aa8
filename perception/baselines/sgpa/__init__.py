"""SGPA-style RGB-D estimator (structure-guided prior adaptation), its network and training."""
