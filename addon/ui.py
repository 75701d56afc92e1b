"""Sidebar panel (3D View > Sidebar > Para-Graph) and menu entries."""

import bpy

from . import props


def add_segment_button(layout, settings):
    op = layout.operator("mesh.paragraph_segment", text="Segment", icon="MOD_EXPLODE")
    props.copy_settings(settings, op)
    return op


def add_unwrap_button(layout, settings):
    op = layout.operator("uv.paragraph_unwrap", text="Unwrap", icon="UV")
    props.copy_unwrap_settings(settings, op)
    return op


class VIEW3D_PT_paragraph(bpy.types.Panel):
    bl_label = "Para-Graph"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Para-Graph"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.scene.paragraph
        obj = context.active_object

        layout.prop(settings, "field")
        if settings.field == "HEIGHT":
            layout.prop(settings, "axis")
            if settings.axis == "CUSTOM":
                layout.prop(settings, "axis_vector")
        elif settings.field == "INTEGRAL_GEODESIC":
            layout.prop(settings, "base_points")
        elif settings.field == "CUSTOM":
            layout.prop(settings, "custom_source")
            if obj is not None and obj.type == "MESH":
                if settings.custom_source == "VERTEX_GROUP":
                    layout.prop_search(settings, "custom_name", obj, "vertex_groups")
                else:
                    layout.prop_search(settings, "custom_name", obj.data, "attributes")
            else:
                layout.prop(settings, "custom_name")
        layout.prop(settings, "space")
        layout.prop(settings, "levels")
        layout.prop(settings, "boundary")
        column = layout.column()
        column.enabled = obj is not None and obj.type == "MESH"
        add_segment_button(column, settings)



class VIEW3D_PT_paragraph_unwrap(bpy.types.Panel):
    """Sub-panel of Para-Graph: the chart parameterization options and the Unwrap button."""

    bl_label = "Unwrap"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Para-Graph"
    bl_parent_id = "VIEW3D_PT_paragraph"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.scene.paragraph
        obj = context.active_object
        for name in ("charts", "weights", "disk", "cylinder", "relax", "reduce_stretch", "stretch_threshold",
                     "margin", "uv_name", "clear_seams", "write_groups"):
            row = layout.row()
            row.active = name != "stretch_threshold" or settings.relax
            row.prop(settings, name)
        column = layout.column()
        column.enabled = obj is not None and obj.type == "MESH"
        add_unwrap_button(column, settings)


def _menu_entry(self, context):
    self.layout.separator()
    op = self.layout.operator("mesh.paragraph_segment", text="Para-Graph Segment")
    props.copy_settings(context.scene.paragraph, op)


def _uv_menu_entry(self, context):
    self.layout.separator()
    op = self.layout.operator("uv.paragraph_unwrap", text="Para-Graph Unwrap")
    props.copy_unwrap_settings(context.scene.paragraph, op)


MENUS = (bpy.types.VIEW3D_MT_object, bpy.types.VIEW3D_MT_edit_mesh)
# The UV menu of the 3D View's Edit Mode (U), and the UV Editor's Unwrap menu.
UV_MENUS = tuple(getattr(bpy.types, name) for name in ("VIEW3D_MT_uv_map", "IMAGE_MT_uvs_unwrap")
                 if hasattr(bpy.types, name))


def register_menus():
    for menu in MENUS:
        menu.append(_menu_entry)
    for menu in UV_MENUS:
        menu.append(_uv_menu_entry)


def unregister_menus():
    for menu in UV_MENUS:
        menu.remove(_uv_menu_entry)
    for menu in MENUS:
        menu.remove(_menu_entry)


classes = (VIEW3D_PT_paragraph, VIEW3D_PT_paragraph_unwrap)
