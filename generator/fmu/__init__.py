"""FMUs of an arm (FMI 2.0 and 3.0): the plant for Model Exchange, the closed loop of a scenario
for Co-Simulation (`flexarm fmu`)."""
from .build import Fmu, build_fmu, write_fmu

__all__ = ["Fmu", "build_fmu", "write_fmu"]
