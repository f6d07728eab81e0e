# SPDX-License-Identifier: GPL-3.0-or-later
"""Auto mode in the operators: which mode the core used, and why, in one report line."""
from __future__ import annotations


def mode_messages(work, morph) -> list[tuple[str, str]]:
    """For Mode Auto: set ``work.mode`` to the mode the morph used ('VOLUME' or 'SURFACE') and
    return the INFO line that says why; nothing for an explicit mode or a linear blend."""
    choice = getattr(morph, "mode_choice", None)  # a LinearBlend has none
    if work.mode != 'AUTO' or choice is None:
        return []
    work.mode = choice.mode.upper()
    return [('INFO', choice.line())]
