"""The task coordinates the controllers track, as data shared by lowering, emission and simulation."""
from __future__ import annotations


def task_rows(nj: int) -> tuple:
    """The controlled rows of rho = (x, y, phi): all three from three joints on (redundant beyond),
    the position for two joints, the angle for one."""
    return (0, 1, 2) if nj >= 3 else (0, 1) if nj == 2 else (2,)
