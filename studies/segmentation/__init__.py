"""Segmenter measurements: mask quality on test scenes (`quality`), design choices on
validation scenes of train instances (`validate`)."""
