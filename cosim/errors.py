"""Exceptions of the co-simulation package."""

from __future__ import annotations


class CosimError(RuntimeError):
    """A co-simulation could not be carried out (an FMU failed, a call was refused)."""


class ConfigurationError(ValueError):
    """A user-supplied setting, file or parameter is invalid; the message says which and why."""


class FMUStepError(CosimError):
    """An FMU returned Discard, Error or Fatal (or raised) during a run.

    Attributes
    ----------
    instance : str
        Name of the FMU instance that failed.
    time : float
        Communication point [s] at which it failed.
    """

    def __init__(self, instance: str, time: float, reason: str):
        super().__init__(f"FMU {instance!r} failed at t = {time:.6g} s: {reason}")
        self.instance = instance
        self.time = time
        self.reason = reason


class SettingsError(ConfigurationError):
    """Settings of a run with one or more problems, every one of them listed.

    Attributes
    ----------
    problems : list of str
        Each problem, a full sentence.
    """

    def __init__(self, problems: list[str], what: str = "The settings"):
        self.problems = list(problems)
        count = f"{len(self.problems)} problem" + ("s" if len(self.problems) != 1 else "")
        lines = "".join(f"\n  - {p}" for p in self.problems)
        super().__init__(f"{what} have {count}:{lines}")
