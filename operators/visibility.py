# SPDX-License-Identifier: GPL-3.0-or-later
"""Whether the new object can be seen, and if not, why: it is linked where the source is, which may
be a hidden or excluded collection."""
from __future__ import annotations


def _layer_path(layer_collection, collection, path=()):
    """The chain of layer collections from the view layer's root down to ``collection``, or None."""
    path = path + (layer_collection,)
    if layer_collection.collection == collection:
        return path
    for child in layer_collection.children:
        found = _layer_path(child, collection, path)
        if found is not None:
            return found
    return None


def _collection_problem(view_layer, collection) -> str:
    path = _layer_path(view_layer.layer_collection, collection)
    if path is None:
        return f"collection '{collection.name}', which is not in the view layer '{view_layer.name}'"
    for lc in path[1:]:  # the root is the scene collection, which cannot be hidden
        where = (f"collection '{collection.name}'" if lc.collection == collection
                 else f"collection '{collection.name}' (inside '{lc.collection.name}')")
        if lc.exclude:
            return f"{where}, which is excluded from the view layer (unchecked in the Outliner)"
        if lc.collection.hide_viewport:
            return f"{where}, which is disabled in viewports"
        if lc.hide_viewport:
            return f"{where}, which is hidden (eye icon in the Outliner)"
    return ""


def hidden_reason(context, obj) -> str:
    """A warning when ``obj`` is not visible in the viewport, saying why; "" when it is."""
    view_layer = context.view_layer
    if view_layer is None:
        return ""
    problems = [_collection_problem(view_layer, c) for c in obj.users_collection]
    if problems and all(problems):
        return (f"The result '{obj.name}' was created in {problems[0]}, like its source; show that "
                "collection in the Outliner to see it")
    if obj.hide_viewport:
        return f"The result '{obj.name}' is disabled in viewports, like its source; enable it in the Outliner"
    if obj.name in view_layer.objects and obj.hide_get(view_layer=view_layer):
        return f"The result '{obj.name}' is hidden, like its source; unhide it (Alt+H) to see it"
    return ""
