"""Transparent-object instance segmentation from RGB: shards of the env's stereo renders, a
plain-torch encoder-decoder, instances from its per-pixel maps, left-right association."""
