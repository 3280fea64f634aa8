"""Training the transparent-object instance segmenter: shards of the env's stereo renders, per-pixel
targets, the loss, the training command and the COCO scoring. Its inference (network, instances,
left-right association, checkpoint reading) is `envs.segmenter`, which the env runs for
`masks="learned"`."""
