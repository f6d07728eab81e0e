# SPDX-License-Identifier: GPL-3.0-or-later
"""User interface of ARAP Morph: preferences, scene settings, sidebar panel and menus."""
from . import menus, panels, preferences, properties, sequence_ui

_modules = (preferences, properties, panels, sequence_ui, menus)


def register():
    for mod in _modules:
        mod.register()


def unregister():
    for mod in reversed(_modules):
        mod.unregister()
