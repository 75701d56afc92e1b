"""Para-Graph Blender add-on: segments a mesh into cones, cylinders and bodies (Patanè et al.,
Section 2) and unwraps it chart by chart (Section 3). Registration only; see props.py,
operators.py, operators_uv.py, ui.py and blender_io.py."""

bl_info = {  # for installation as a legacy add-on; extensions read blender_manifest.toml
    "name": "Para-Graph",
    "author": "Para-Graph developers",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "View3D > Sidebar > Para-Graph",
    "description": "Graph-based segmentation into cones, cylinders and bodies, and UV unwrapping",
    "category": "Mesh",
}

import bpy

from . import operators, operators_uv, props, ui

classes = (*props.classes, *operators.classes, *operators_uv.classes, *ui.classes)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    props.register_scene_properties()
    ui.register_menus()


def unregister():
    ui.unregister_menus()
    props.unregister_scene_properties()
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
