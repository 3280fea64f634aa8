"""Depth sensors: `active_stereo` (IR dot projector + SGBM), `heuristic` and `none`."""

SENSORS = ("active_stereo", "heuristic", "none")


def check_sensor(name: str) -> str:
    """Return `name` if it is a known depth sensor, else raise ValueError."""
    if name not in SENSORS:
        raise ValueError(f"unknown depth sensor {name!r}; expected one of {', '.join(SENSORS)}")
    return name
