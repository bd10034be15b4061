"""Linear forms in the parameters: how a compact program says where a face is.

Every face of every part in a compact extracted program is a constant plus a sum of parameters
times coefficients (`seat_height - seat_thickness`, `seat_width / 2 - 0.04`). Keeping them as
forms, not strings, lets sizes and centres (differences and midpoints of faces) simplify before
they are written, so a leg is `cube(size=(leg_thickness, …))`, not `(a + b) - (a + b - c)`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from proc3d.extract.boxes import num

EPS = 1e-9  # a coefficient or constant this small is written as nothing


@dataclass(frozen=True)
class Form:
    const: float = 0.0
    terms: tuple[tuple[str, float], ...] = field(default=())  # (parameter, coefficient), in first-use order

    @staticmethod
    def param(name: str, coef: float = 1.0) -> Form:
        return Form(0.0, ((name, coef),))

    def __add__(self, other: Form | float) -> Form:
        if not isinstance(other, Form):
            return Form(self.const + other, self.terms)
        coefs = dict(self.terms)
        for name, c in other.terms:
            coefs[name] = coefs.get(name, 0.0) + c
        return Form(self.const + other.const, tuple((n, c) for n, c in coefs.items() if abs(c) > EPS))

    def __sub__(self, other: Form | float) -> Form:
        return self + (other * -1.0 if isinstance(other, Form) else -other)

    def __mul__(self, k: float) -> Form:
        return Form(self.const * k, tuple((n, c * k) for n, c in self.terms if abs(c * k) > EPS))

    def value(self, env: dict[str, float]) -> float:
        return self.const + sum(c * env[n] for n, c in self.terms)

    def is_zero(self) -> bool:
        return not self.terms and abs(self.const) < EPS

    def text(self) -> str:
        """PCG arithmetic for the form: `seat_width / 2 - leg_thickness / 2 + 0.01`."""
        out = ""
        for name, c in self.terms:
            term = _term(name, abs(c))
            if not out:
                out = term if c > 0 else f"-{term}"
            else:
                out += f" {'+' if c > 0 else '-'} {term}"
        if abs(self.const) >= EPS or not out:
            k = num(abs(self.const))
            if not out:
                return num(self.const)
            if k != "0":
                out += f" {'+' if self.const > 0 else '-'} {k}"
        return out


def _term(name: str, c: float) -> str:
    if abs(c - 1) < EPS:
        return name
    inverse = 1 / c
    if abs(inverse - round(inverse)) < 1e-9 and round(inverse) > 1:
        return f"{name} / {round(inverse)}"
    return f"{num(c)} * {name}"


def vector(forms: tuple[Form, Form, Form]) -> str:
    return "(" + ", ".join(f.text() for f in forms) + ")"
