"""Small helpers every package may use (it imports none of the project's packages): atomic file
writes (`common.atomic`) and the one worker pool (`common.workers`)."""
