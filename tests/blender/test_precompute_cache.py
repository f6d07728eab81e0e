"""The precompute cache stays bounded: memory and .npz files by size, least recently used first;
sizes and a Clear button in the preferences; the memory cache is emptied on unregister."""
import os
import sys

import numpy as np
import pytest
from bhelpers import mesh_object, tube


@pytest.fixture
def cache(blender):
    return sys.modules[f"{blender.module.__name__}.operators.precompute_cache"]


@pytest.fixture
def prefs(bpy, blender, cache):
    p = bpy.context.preferences.addons[blender.module.__name__].preferences
    yield p
    p.memory_cache_mb, p.disk_cache_mb = cache.DEFAULT_MEMORY_MB, cache.DEFAULT_DISK_MB


def npz_files(folder):
    return sorted(f for f in os.listdir(folder) if f.endswith(".npz"))


def bake(bpy, stretch):
    v, f = tube(rings=40, segments=40)
    if "Src" not in bpy.data.objects:
        mesh_object(bpy, "Src", v, f)
    name = f"Tgt{stretch}"
    if name not in bpy.data.objects:
        mesh_object(bpy, name, v * [1.0, 1.0, stretch], f, location=(2, 0, 0))
    assert bpy.ops.arap_morph.morph_meshes(source="Src", target=name, mode='SURFACE', frame_start=1,
                                           frame_end=2) == {'FINISHED'}
    return bpy.context.view_layer.objects.active["arap_morph"]["cached"]


def test_memory_cache_is_bounded_least_recently_used_first(bpy, blender, cache, prefs):
    cache.clear_memory()
    assert not bake(bpy, 1.1)
    _, one = cache.memory_usage()
    assert one > 1 << 20  # the estimate covers the arrays and the factor of a 1,600-vertex morph
    src = bpy.data.objects["Src"].data
    src.calc_loop_triangles()
    room = cache.BYTES_PER_ELEMENT * (len(src.vertices) + len(src.loop_triangles))  # made before each build
    # room for one entry and a new build, not for two entries and a new build
    prefs.memory_cache_mb = int(np.ceil((1.5 * one + room) / cache.MB))
    limit = prefs.memory_cache_mb * cache.MB
    assert one + room <= limit < 2 * one + room
    for stretch in (1.2, 1.3):
        assert not bake(bpy, stretch)
    n, used = cache.memory_usage()
    assert n == 2 and used <= limit  # 1.1 was evicted
    assert bake(bpy, 1.2)  # a hit makes 1.2 the most recent ...
    assert not bake(bpy, 1.4)  # ... so 1.3 goes now
    keys = list(cache._memory)
    assert len(keys) == 2 and cache.memory_usage()[1] <= limit
    prefs.memory_cache_mb = 0  # nothing fits: nothing is kept (the .npz files still are)
    assert cache.memory_usage() == (0, 0)
    assert bake(bpy, 1.3)  # from its file
    assert cache.memory_usage() == (0, 0)


def test_disk_cache_is_bounded_and_point_caches_are_never_removed(bpy, blender, cache, prefs):
    folder = str(blender.cache_dir)
    for f in npz_files(folder):
        os.remove(os.path.join(folder, f))
    keep = blender.cache_dir / "someone.pc2"
    keep.write_bytes(b"POINTCACHE2\0")
    try:
        prefs.disk_cache_mb = 0
        for stretch in (1.5, 1.6, 1.7):
            bake(bpy, stretch)
            assert len(npz_files(folder)) == 1  # only the file just written stays
        assert keep.read_bytes() == b"POINTCACHE2\0"
    finally:
        keep.unlink()


def test_prune_disk_removes_least_recently_used_first(cache, tmp_path):
    names = [f"A__B__{i:016x}.npz" for i in range(4)]
    for age, name in enumerate(names):
        p = tmp_path / name
        p.write_bytes(b"x" * 1000)
        os.utime(p, (1e9 + 100 * (4 - age), 1e9 + 100 * (4 - age)))  # names[0] most recently used
    (tmp_path / "other.npz").write_bytes(b"y" * 5000)  # not a precompute file: never removed
    cache.touch(str(tmp_path / names[3]))  # just used
    old = cache.limits.disk_bytes
    try:
        cache.limits.disk_bytes = 2500
        removed = cache.prune_disk(str(tmp_path))
    finally:
        cache.limits.disk_bytes = old
    assert sorted(os.path.basename(p) for p in removed) == sorted([names[2], names[1]])
    assert sorted(os.listdir(tmp_path)) == sorted([names[0], names[3], "other.npz"])


def test_preferences_show_the_sizes_and_clear_them(bpy, blender, cache, prefs):
    bake(bpy, 1.8)
    clear_cache = sys.modules[f"{blender.module.__name__}.operators.clear_cache"]
    mem_line, disk_line = clear_cache.usage_text(bpy.context)
    n_mem, mem = cache.memory_usage()
    assert n_mem >= 1 and mem_line == f"In memory: {mem / cache.MB:.1f} MB ({n_mem} morphs)"
    assert disk_line.startswith("On disk: ") and str(blender.cache_dir) in disk_line
    pc2 = blender.cache_dir / "played.pc2"
    pc2.write_bytes(b"POINTCACHE2\0")
    try:
        assert bpy.ops.arap_morph.clear_precompute_cache() == {'FINISHED'}
        assert cache.memory_usage() == (0, 0) and npz_files(blender.cache_dir) == []
        assert pc2.exists()
    finally:
        pc2.unlink()


def test_unregister_empties_the_memory_cache(bpy, blender, cache):
    bake(bpy, 1.9)
    assert cache.memory_usage()[0] >= 1
    bpy.ops.preferences.addon_disable(module=blender.module.__name__)
    try:
        assert cache.memory_usage() == (0, 0)
    finally:
        assert bpy.ops.preferences.addon_enable(module=blender.module.__name__) == {'FINISHED'}
