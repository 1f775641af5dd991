"""Helpers shared by the description tests: a valid robot text and error-location look-up."""

from __future__ import annotations

import pytest

from vdcgraph.errors import ConfigError
from vdcgraph.graph.load import load_robot_text

VALID = """\
schema_version: 1
name: t
subsystems:
  base:
    type: base
    k_fB: 10.0
    k_mB: 10.0
  link:
    type: flexible_link
    rho: 0.95
    EI: 500
    length: 1.5
    sections: 100
  tip:
    type: end_effector
    lambda_f: 1.0
    lambda_m: 1.0
connections:
  - [base.T, link.B]
  - [link.T, tip.B]
simulation:
  dt: 1e-3
  duration: 10
"""


def at(text: str, needle: str, nth: int = 0, file: str = "x.yaml", skip: int = 0) -> str:
    """``file:line:col`` of the nth occurrence of ``needle`` in ``text`` (1-based), ``skip`` chars on."""
    pos = -1
    for _ in range(nth + 1):
        pos = text.index(needle, pos + 1)
    line = text.count("\n", 0, pos) + 1
    col = pos - (text.rfind("\n", 0, pos) + 1) + 1 + skip
    return f"{file}:{line}:{col}"


def errors(text: str, **kw) -> list[str]:
    """The lines of the ConfigError that loading ``text`` must raise."""
    with pytest.raises(ConfigError) as info:
        load_robot_text(text, "x.yaml", **kw)
    return str(info.value).splitlines()
