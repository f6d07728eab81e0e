# SPDX-License-Identifier: GPL-3.0-or-later
"""Core messages call the two shapes of a morph "source" and "target" and the keys of a sequence
"key shape 0", "key shape 1", ...: the operators put the objects' names in (core stays bpy-free and
knows no names)."""
from __future__ import annotations

import re


def name_roles(text: str, source: str, target: str) -> str:
    """``text`` with the first mention of each role named: "target simplices 3, 7 have zero size" ->
    "target 'Pose' simplices 3, 7 have zero size", "target surface self-intersects" -> "target 'Pose'
    surface self-intersects". ``source`` / ``target``: what follows the role word, e.g. "'Rest'" or
    "key 'Smile'". A message that names them already is returned as it is."""
    for role, label in (("source", source), ("target", target)):
        if label in text:
            continue
        text = re.sub(rf"\b({role})\b", lambda m: f"{m.group(1)} {label}", text, count=1,
                      flags=re.IGNORECASE)
    return text


def name_keys(text: str, names: list[str]) -> str:
    """``text`` with the core's key numbers replaced by the key names: "key shape 2 surface
    self-intersects" -> "key 'Run3' surface self-intersects"."""
    return re.sub(r"\bkey shape (\d+)\b",
                  lambda m: f"key '{names[int(m.group(1))]}'" if int(m.group(1)) < len(names) else m.group(0), text)
