"""Errors several packages raise and catch alike."""
from __future__ import annotations


class CheckpointError(RuntimeError):
    """A checkpoint directory is missing, incomplete, corrupt, or does not match its config."""
