"""Scenes, PyBullet world, Mitsuba rendering, sensors and the gymnasium environment."""
