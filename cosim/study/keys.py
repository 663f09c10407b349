"""The keys under which the reproduction stores its runs, and finds them again: the one
place that writes them (``reproduce`` runs, ``report`` and ``figures`` look up).

``b/ft`` is road b with the ft controller at the nominal delay; ``a/emod-pe`` the same with
the persistently exciting FLS set-up; ``b/nocomp@10`` a delay other than the nominal one,
in ms; ``robust/ft@52.5`` a run of the delay-robustness study.
"""

from __future__ import annotations


def _ms(delay: float) -> str:
    return f"{delay * 1e3:g}"


def run_key(road: str, controller: str, *, delay: float | None = None, pe: bool = False) -> str:
    """Key of a run of the paper's set-up: ``road`` 'a' or 'b', a controller name, a delay
    [s] other than the nominal one, or the PE set-up."""
    return f"{road}/{controller}{'-pe' if pe else ''}" + (f"@{_ms(delay)}" if delay else "")


def robust_key(controller: str, delay: float) -> str:
    """Key of a run of the delay-robustness study at ``delay`` [s]."""
    return f"{robust_prefix(controller)}{_ms(delay)}"


def robust_prefix(controller: str) -> str:
    """What every key of ``controller``'s robustness runs starts with."""
    return f"robust/{controller}@"
