"""Units of an FMU's variables: products of powers of kg, m, s, rad and N, named as Modelica
names them ("N.m/rad", "kg.m2", "1/s") and expanded into the SI base units an FMI
<UnitDefinitions> element gives each (N = kg m s^-2)."""
from __future__ import annotations

from dataclasses import dataclass

SYMBOLS = ("N", "kg", "m", "s", "rad")
BASE = {"N": {"kg": 1, "m": 1, "s": -2}, "kg": {"kg": 1}, "m": {"m": 1}, "s": {"s": 1},
        "rad": {"rad": 1}}


@dataclass(frozen=True)
class Unit:
    """A product of powers of SYMBOLS, ((symbol, exponent), ...) in SYMBOLS order, zero
    exponents left out: Unit.parse("N m^2") * Unit.parse("1/m") is N.m."""
    factors: tuple = ()

    @staticmethod
    def parse(text: str) -> "Unit":
        """"kg m^2", "N m s/rad", "1/m", "1": a space-separated product, one optional '/'."""
        numerator, _, denominator = text.partition("/")
        unit = Unit()
        for part, sign in ((numerator, 1), (denominator, -1)):
            for token in part.split():
                if token == "1":
                    continue
                symbol, _, power = token.partition("^")
                if symbol not in BASE:
                    raise ValueError(f"unknown unit symbol {symbol!r} in {text!r}")
                unit = unit * Unit(((symbol, sign * int(power or 1)),))
        return unit

    def __mul__(self, other: "Unit") -> "Unit":
        powers = dict(self.factors)
        for symbol, exponent in other.factors:
            powers[symbol] = powers.get(symbol, 0) + exponent
        return Unit(tuple((s, powers[s]) for s in SYMBOLS if powers.get(s)))

    def __truediv__(self, other: "Unit") -> "Unit":
        return self * other ** -1

    def __pow__(self, k: int) -> "Unit":
        return Unit(tuple((s, e * k) for s, e in self.factors))

    @property
    def dimensionless(self) -> bool:
        return not self.factors

    @property
    def name(self) -> str:
        """Modelica's spelling: "N.m/rad", "kg.m2", "1/s", "m/(s.rad)"; "1" when dimensionless."""
        def product(factors):
            return ".".join(s + (str(e) if e != 1 else "") for s, e in factors)
        up = [(s, e) for s, e in self.factors if e > 0]
        down = [(s, -e) for s, e in self.factors if e < 0]
        text = product(up) or "1"
        if not down:
            return text
        return text + (f"/{product(down)}" if len(down) == 1 else f"/({product(down)})")

    @property
    def base(self) -> dict:
        """The SI base-unit exponents {kg: 1, m: 2, s: -2, rad: 0 ...}, zeros left out."""
        out = {}
        for symbol, exponent in self.factors:
            for base, e in BASE[symbol].items():
                out[base] = out.get(base, 0) + e * exponent
        return {k: v for k, v in out.items() if v}


KG, M, S, RAD, N = (Unit.parse(s) for s in ("kg", "m", "s", "rad", "N"))
ONE = Unit()
