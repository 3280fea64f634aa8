"""Wall-clock budget of a GPU run: one absolute deadline per stage, derived from --minutes.

Pure functions, standard library only (the orchestrator runs before any package is installed).
Times are seconds since the run started. The set-up stage has its own limit; what is left after
it goes, in order, to the fixed-size stages (collision hulls, render timing, test data, export,
evaluations) and to the two flexible ones (training data, training), which share the rest.
A stage that ends early leaves its time to the next one, because deadlines are absolute.
"""
from __future__ import annotations

from dataclasses import dataclass, field

STAGES = ("collision", "render", "test_data", "train_data", "train", "export", "nocs_eval", "pose_eval", "score")
"""The stages after set-up, in the order they run."""
FLEXIBLE = ("train_data", "train")
MIN_MINUTES, MAX_MINUTES = 3.0, 240.0


@dataclass(frozen=True)
class BudgetConfig:
    """How --minutes is split between the stages."""

    minutes: float = 12.0
    """Whole run, set-up included (the machine's start-up is not)."""
    setup_fraction: float = 0.35
    """Set-up (finding or installing packages, probing CUDA) must end by this fraction of the run."""
    fixed_s: dict[str, float] = field(default_factory=lambda: {
        "collision": 40.0, "render": 45.0, "test_data": 45.0, "export": 20.0, "nocs_eval": 30.0,
        "pose_eval": 90.0, "score": 25.0})
    """Seconds planned for each fixed-size stage (scaled down when the run is short)."""
    fixed_share_max: float = 0.5
    """The fixed stages take at most this share of the time left after set-up."""
    train_data_share: float = 0.35
    """Share of the flexible time spent rendering training data; training gets the rest."""
    finish_s: float = 10.0
    """Reserve at the end for the final summary."""

    def __post_init__(self) -> None:
        check_minutes(self.minutes)
        missing = set(STAGES) - set(FLEXIBLE) - set(self.fixed_s)
        if missing:
            raise ValueError(f"fixed_s lacks stages {sorted(missing)}")
        for name, value in (("setup_fraction", self.setup_fraction), ("fixed_share_max", self.fixed_share_max),
                            ("train_data_share", self.train_data_share)):
            if not 0 < value < 1:
                raise ValueError(f"{name} must be in (0, 1), got {value}")

    @property
    def total_s(self) -> float:
        return 60.0 * self.minutes

    @property
    def setup_deadline_s(self) -> float:
        return self.setup_fraction * self.total_s


def toy_budget(minutes: float = 10.0) -> BudgetConfig:
    """The --toy run's budget: a safety net only (its stages have fixed, tiny sizes), so each fixed
    stage may take a minute on a loaded machine."""
    return BudgetConfig(minutes=minutes, fixed_s={name: 60.0 for name in STAGES if name not in FLEXIBLE},
                        fixed_share_max=0.8)


def check_minutes(minutes: float) -> float:
    """`minutes` if it lies in [MIN_MINUTES, MAX_MINUTES], else ValueError naming the range."""
    if not MIN_MINUTES <= minutes <= MAX_MINUTES:
        raise ValueError(f"--minutes must be in [{MIN_MINUTES:g}, {MAX_MINUTES:g}], got {minutes:g}")
    return minutes


def stage_deadlines(budget: BudgetConfig, setup_end_s: float) -> dict[str, float]:
    """Deadline (s since the start) of each stage of STAGES, given when set-up ended.

    The fixed stages get their `fixed_s`, scaled down together when they would take more than
    `fixed_share_max` of the time left; the flexible time is split by `train_data_share`. The last
    deadline is `total_s - finish_s`. ValueError when set-up left no time at all.
    """
    end = budget.total_s - budget.finish_s
    left = end - setup_end_s
    if left <= 0:
        raise ValueError(f"set-up took {setup_end_s:.0f} s of a {budget.total_s:.0f} s run: "
                         "no time left for the stages")
    fixed_total = sum(budget.fixed_s.values())
    scale = min(1.0, budget.fixed_share_max * left / fixed_total)
    flexible = left - scale * fixed_total
    seconds = {name: scale * budget.fixed_s[name] for name in budget.fixed_s}
    seconds["train_data"] = budget.train_data_share * flexible
    seconds["train"] = flexible - seconds["train_data"]
    deadlines, clock = {}, setup_end_s
    for name in STAGES:
        clock += seconds[name]
        deadlines[name] = clock
    deadlines[STAGES[-1]] = end  # no rounding drift past the end
    return deadlines


def planned_steps(seconds: float, step_s: float, safety: float = 0.85, max_steps: int | None = None) -> int:
    """Optimisation steps that fit `seconds` at `step_s` per step, times `safety` (data loading,
    checkpoints, validation), at least 1 and at most `max_steps`."""
    if step_s <= 0:
        raise ValueError(f"step time must be > 0, got {step_s}")
    steps = max(1, int(safety * max(seconds, 0.0) / step_s))
    return min(steps, max_steps) if max_steps is not None else steps
