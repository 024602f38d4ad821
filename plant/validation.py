"""Parameter checks shared by the models: an invalid value raises
:class:`ParameterError`, which names the parameter and says what is allowed."""
from __future__ import annotations

import math

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


class ParameterError(ValueError):
    """A physically invalid parameter. ``name`` is the parameter's name."""

    def __init__(self, name: str, message: str):
        super().__init__(f"parameter '{name}': {message}")
        self.name = name
        self.reason = message


class StepError(ValueError):
    """A step the model refuses, for the reason its message gives (a state it cannot go on
    from); a host sees it as a refused step with that message."""


def finite(name: str, value: object) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(name, f"must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ParameterError(name, f"must be finite, got {x}")
    return x


def one_of(name: str, value: object, choices: tuple[str, ...]) -> str:
    """``value`` when it is one of ``choices`` (a model's options: a kind, a mode)."""
    if value not in choices:
        raise ParameterError(name, f"must be one of {choices}, got {value!r}")
    return str(value)


def positive(name: str, value: object) -> float:
    x = finite(name, value)
    if x <= 0.0:
        raise ParameterError(name, f"must be > 0, got {x}")
    return x


def nonnegative(name: str, value: object) -> float:
    x = finite(name, value)
    if x < 0.0:
        raise ParameterError(name, f"must be >= 0, got {x}")
    return x


def integer(name: str, value: object, lo: int, hi: int | None = None) -> int:
    if isinstance(value, bool) or not (isinstance(value, int) or (
            isinstance(value, float) and value.is_integer())) or value < lo or (hi is not None and value > hi):
        allowed = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ParameterError(name, f"must be an integer {allowed}, got {value!r}")
    return int(value)


def in_open_interval(name: str, value: object, lo: float, hi: float) -> float:
    x = finite(name, value)
    if not lo < x < hi:
        raise ParameterError(name, f"must lie in ({lo}, {hi}), got {x}")
    return x


def vector(name: str, value: object, n: int = 3) -> tuple[float, ...]:
    try:
        items = list(value)  # type: ignore[call-overload]
    except TypeError:
        raise ParameterError(name, f"must be a sequence of {n} numbers, got {value!r}") from None
    if len(items) != n:
        raise ParameterError(name, f"must have {n} components, got {len(items)}")
    return tuple(finite(name, x) for x in items)


def inertia(J: object) -> tuple[Mat3, Mat3]:
    """Validate ``J`` (3x3 nested sequence, or 3 principal moments) and return
    ``(J, J^-1)`` as 3x3 tuples of floats."""
    try:
        rows: list[list[object]] | None = [list(r) for r in J]  # type: ignore[attr-defined]
    except TypeError:
        rows = None
    if rows is not None and len(rows) == 3 and all(len(r) == 3 for r in rows):
        Jm = [[finite("J", x) for x in r] for r in rows]
    else:
        diag = vector("J", J)
        Jm = [[diag[0], 0.0, 0.0], [0.0, diag[1], 0.0], [0.0, 0.0, diag[2]]]
    scale = max(abs(x) for r in Jm for x in r)
    for i in range(3):
        for j in range(i + 1, 3):
            if abs(Jm[i][j] - Jm[j][i]) > 1e-12 * scale:
                raise ParameterError("J", f"must be symmetric, J[{i}][{j}] = {Jm[i][j]} "
                                          f"!= J[{j}][{i}] = {Jm[j][i]}")
    Jm = [[0.5 * (Jm[i][j] + Jm[j][i]) for j in range(3)] for i in range(3)]
    # Positive definiteness by Cholesky factorisation: every pivot must be > 0.
    L = [[0.0] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(i + 1):
            s = Jm[i][j] - sum(L[i][k] * L[j][k] for k in range(j))
            if i == j:
                if not s > 0.0:
                    raise ParameterError("J", f"must be positive definite, got {Jm}")
                L[i][i] = math.sqrt(s)
            else:
                L[i][j] = s / L[j][j]
    a, b, c = Jm[0]
    _, d, e = Jm[1]
    f = Jm[2][2]
    det = a * (d * f - e * e) - b * (b * f - e * c) + c * (b * e - d * c)
    inv = ((d * f - e * e, c * e - b * f, b * e - c * d),
           (c * e - b * f, a * f - c * c, b * c - a * e),
           (b * e - c * d, b * c - a * e, a * d - b * b))
    Jinv = ((inv[0][0] / det, inv[0][1] / det, inv[0][2] / det),
            (inv[1][0] / det, inv[1][1] / det, inv[1][2] / det),
            (inv[2][0] / det, inv[2][1] / det, inv[2][2] / det))
    return ((Jm[0][0], Jm[0][1], Jm[0][2]), (Jm[1][0], Jm[1][1], Jm[1][2]), (Jm[2][0], Jm[2][1], Jm[2][2])), Jinv
