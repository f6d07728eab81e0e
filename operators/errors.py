# SPDX-License-Identifier: GPL-3.0-or-later
"""The two exceptions the operators turn into reports (never into tracebacks)."""


class MorphError(Exception):
    """A user-facing problem: the operator reports the message and cancels."""


class MorphCancelled(Exception):
    """The user cancelled a long step."""
