"""Headless Blender (the bpy module) with the Para-Graph add-on registered from the source tree.

bpy starts from factory settings so that the user's preferences and add-ons never leak in. The
add-on is imported as the package `addon` from the repository root, and the native module as
`paragraph` (PYTHONPATH=<build>/python)."""

import importlib
import pathlib
import sys

import bpy
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def clear_data():
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    for mesh in list(bpy.data.meshes):
        bpy.data.meshes.remove(mesh)


@pytest.fixture(scope="session")
def addon():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    module = importlib.import_module("addon")
    module.register()
    yield module
    module.unregister()


@pytest.fixture
def scene(addon):
    """An empty scene with the add-on registered; cleared again afterwards."""
    clear_data()
    yield bpy.context.scene
    if bpy.context.object is not None and bpy.context.object.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")
    clear_data()
