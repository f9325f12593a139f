"""The six identification methods of chapter 09, by key and by the issue's letter
(no heavy import: the configuration layer reads the choices from here)."""
from __future__ import annotations

from dataclasses import dataclass

from ..validation import check


@dataclass(frozen=True)
class Method:
    """One method: its key, letter, label and the row of the paper's Table I it stands for."""

    key: str
    letter: str
    label: str
    paper_row: str | None


METHODS = {m.key: m for m in (
    Method("sparse", "a", "sparse regression (Algorithm 1)", "Sparse Regression"),
    Method("dmdc", "b", "DMD with control (pydmd)", "DMD"),
    Method("linear_ls", "c", "least-squares linear state space (black box)",
           "Least Squared Parameter Identification (black-box stand-in)"),
    Method("edmdc", "d", "EDMD with control, polynomial dictionary", "Koopman Theory"),
    Method("physics", "e", "physics model (the bound)", None),
    Method("physics_ls", "f", "physics structure, parameters by least squares",
           "Least Squared Parameter Identification"),
)}
LETTERS = {m.letter: k for k, m in METHODS.items()}
#: values of chapter 09's ``method`` knob
CHOICES = ("all",) + tuple(LETTERS) + tuple(METHODS)


def resolve(method) -> list:
    """The method keys a chapter runs for ``method`` (``"all"``, a letter or a key); the
    physics bound is always among them."""
    method = check("method", method, choices=CHOICES)
    if method == "all":
        return list(METHODS)
    key = LETTERS.get(method, method)
    return [key] if key == "physics" else [key, "physics"]
