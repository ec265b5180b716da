"""The validation cases by name, and the checks of a request (docs/validation.md §1).

A case is a function ``run(spacing, out_dir, progress) -> CaseResult``; its modules import
Taichi only when it runs. A resumable case's function also takes ``checkpoint``, a
:class:`~validation.checkpoint.PressCheckpoint` that lets a killed run resume.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass

from rover_terrain_env.validation import ParameterError, check_choice, check_range
from validation.result import CaseResult

#: spacings a case accepts [m]: 4 cm is the coarsest that resolves the smallest set-up
SPACING_RANGE = (0.004, 0.04)


@dataclass(frozen=True)
class Case:
    """A registered case.

    Attributes:
        name: registry name.
        module: module that implements it.
        function: name of its run function.
        summary: one line on what it compares.
        default_spacing: spacing used when none is asked [m].
        resumable: whether its run function takes a ``checkpoint``.
    """

    name: str
    module: str
    function: str
    summary: str
    default_spacing: float = 0.02
    resumable: bool = False

    def runner(self) -> Callable[..., CaseResult]:
        """The case's run function ``(spacing, out_dir, progress, **options)`` (imports its
        module)."""
        return getattr(importlib.import_module(self.module), self.function)


CASES: dict[str, Case] = {
    case.name: case
    for case in (
        Case(
            "column-axisymmetric",
            "validation.cases.column_collapse",
            "run_axisymmetric",
            "runout and height of cylindrical columns, a = 1 and 3, vs Lube et al. 2004",
        ),
        Case(
            "column-quasi-2d",
            "validation.cases.column_collapse",
            "run_quasi_2d",
            "runout and height of columns between two walls, a = 1 and 3, vs Lube et al. 2005",
        ),
        Case(
            "k0",
            "validation.cases.at_rest",
            "run",
            "at-rest stress ratio of a settled bed vs nu/(1-nu) and Jaky",
        ),
        Case(
            "bearing-capacity",
            "validation.cases.bearing_capacity",
            "run",
            "pressure under a square plate vs Meyerhof, Hansen and Vesic q_u",
            resumable=True,
        ),
        Case(
            "cylinder-penetration",
            "validation.cases.cylinder_penetration",
            "run",
            "load of a 4-inch cylinder pushed into loose crushed scoria vs Bendix 1968 test 95",
            resumable=True,
        ),
        Case(
            "wheel-drawbar",
            "validation.cases.wheel_drawbar",
            "run",
            "pressed and driven sinkage, drawbar pull vs slip: 62.5 mm wheel vs Pavlov & Johnson",
        ),
    )
}


def resolve_cases(name: str | None) -> list[Case]:
    """The case called ``name``, or every case for None; ParameterError for an unknown name."""
    if name is None:
        return list(CASES.values())
    return [CASES[check_choice("case", name, CASES)]]


def resolve_case_spacing(value: float | str) -> float:
    """The spacing [m] as a float inside ``SPACING_RANGE``, else ParameterError."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"spacing={value!r} is not a number") from None
    return check_range("spacing", number, *SPACING_RANGE, unit="m")
