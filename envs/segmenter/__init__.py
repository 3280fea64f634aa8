"""The learned detection input: the trained instance segmenter's inference (network, instances of
one view, left-right association into stereo slots, checkpoint reading). Its training, data and
scoring are in `perception.segmentation`."""
