"""The exception the solver stages raise to abandon an object with a reason."""


class SolverError(Exception):
    """Raised inside the solver stages to abandon an object with a reason (caught by `solve`)."""
