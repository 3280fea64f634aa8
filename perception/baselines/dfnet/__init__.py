"""Depth completion in the manner of TransCG's DFNet: network, frames and shards, training, and
the completion step the `_completed` estimators run before SPD/SGPA."""
