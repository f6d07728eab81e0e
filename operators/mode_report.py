# SPDX-License-Identifier: GPL-3.0-or-later
"""What the core's report of a mesh morph says, as report lines: which mode Auto used and why, and
the core's warnings with the two shapes named."""
from __future__ import annotations

from .role_names import name_roles

#: The core's own line about inverted target tetrahedra (the operators word it with the target named).
_CORE_INVERTED = "target tets are inverted"


def mode_messages(work, morph) -> list[tuple[str, str]]:
    """For Mode Auto: set ``work.mode`` to the mode the morph used ('VOLUME' or 'SURFACE') and
    return the INFO line that says why; nothing for an explicit mode or a linear blend."""
    choice = getattr(morph, "mode_choice", None)  # a LinearBlend has none
    if work.mode != 'AUTO' or choice is None:
        return []
    work.mode = choice.mode.upper()
    return [('INFO', choice.line())]


def report_warnings(report, source: str, target: str, mode: str) -> list[tuple[str, str]]:
    """The first three warnings of a core ``MorphReport`` (None: a linear blend) with ``source`` and
    ``target`` ("'Rest'", "key 'Smile'") named, and one line for inverted target tetrahedra."""
    if report is None:
        return []
    lines = [('WARNING', name_roles(str(w), source, target)) for w in report.warnings
             if _CORE_INVERTED not in str(w)][:3]
    n = report.inverted_target_tets
    if n:
        hint = "; try a larger Tet Edge Length" if mode == 'VOLUME' else ""
        what = "tetrahedron is" if n == 1 else "tetrahedra are"
        lines.append(('WARNING', f"{n} {what} inverted in the target {target} (its surface folds, "
                                 f"self-overlaps or is degenerate there){hint}"))
    return lines
