"""The ablation's rows and the estimators that load a trained row for the benchmark.

Row r (1-8) switches A (back view), B (parallax attention), C (epipolar loss) as in the paper's
table; a `Variant` is a row trained from one seed. `variant_estimator(name)` is what the
benchmark loads for `studies.ablation.variants:<name>` (module attribute lookup, PEP 562).
"""
from __future__ import annotations

import functools
import re
from dataclasses import dataclass

ROWS: dict[int, tuple[bool, bool, bool]] = {
    1: (False, False, False), 2: (True, False, False), 3: (False, True, False), 4: (False, False, True),
    5: (True, True, False), 6: (True, False, True), 7: (False, True, True), 8: (True, True, True),
}
"""row -> (A back-view NOCS, B parallax attention, C epipolar loss)."""
FULL_ROW = 8
SWITCHES = (("back_view", "--no-back-view"), ("parallax_attention", "--no-parallax-attention"),
            ("epipolar", "--no-epipolar-loss"))
"""(switch, the training command's flag that turns it off), in the order of ROWS' tuples."""
NAME = re.compile(r"row([1-8])_seed(\d+)")


@dataclass(frozen=True)
class Variant:
    """One row trained from one seed."""

    row: int
    seed: int

    def __post_init__(self) -> None:
        if self.row not in ROWS:
            raise ValueError(f"ablation row must be one of 1-8, got {self.row!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"ablation seed must be an integer >= 0, got {self.seed!r}")

    @property
    def name(self) -> str:
        return f"row{self.row}_seed{self.seed}"

    @property
    def switches(self) -> dict[str, bool]:
        return dict(zip((s for s, _ in SWITCHES), ROWS[self.row]))

    @property
    def flags(self) -> list[str]:
        """The training command's flags of this row (the switches it turns off)."""
        return [flag for (_, flag), on in zip(SWITCHES, ROWS[self.row]) if not on]

    @property
    def estimator_spec(self) -> str:
        return f"{__name__}:{self.name}"

    @classmethod
    def parse(cls, name: str) -> "Variant":
        match = NAME.fullmatch(name)
        if not match:
            raise ValueError(f"{name!r} is not an ablation variant name (rowR_seedS)")
        return cls(int(match.group(1)), int(match.group(2)))


def plan(rows: list[int], seed: int, spread_seed: int | None, spread_rows: tuple[int, ...] = (1, FULL_ROW)
         ) -> list[Variant]:
    """Every row from `seed`, plus `spread_rows` again from `spread_seed` (the run-to-run spread)."""
    variants = [Variant(r, seed) for r in rows]
    if spread_seed is not None:
        if spread_seed == seed:
            raise ValueError("the spread seed must differ from the main seed")
        variants += [Variant(r, spread_seed) for r in spread_rows if r in rows]
    return variants


def make_variant_estimator(name: str, checkpoint: str):
    """StereoPose on a variant's checkpoint, named `ablation_<name>`; rows without the back view
    solve from the front view alone."""
    from perception.stereopose.estimator import StereoPoseEstimator

    variant = Variant.parse(name)
    estimator = StereoPoseEstimator(checkpoint, use_back=variant.switches["back_view"])
    estimator.name = f"ablation_{name}"
    return estimator


def __getattr__(attr: str):
    if NAME.fullmatch(attr):
        return functools.partial(make_variant_estimator, attr)
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")
