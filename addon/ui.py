"""Sidebar panel (3D View > Sidebar > Para-Graph) and menu entries."""

import bpy

from . import props


def add_segment_button(layout, settings):
    op = layout.operator("mesh.paragraph_segment", text="Segment", icon="MOD_EXPLODE")
    props.copy_settings(settings, op)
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


def _menu_entry(self, context):
    self.layout.separator()
    op = self.layout.operator("mesh.paragraph_segment", text="Para-Graph Segment")
    props.copy_settings(context.scene.paragraph, op)


MENUS = (bpy.types.VIEW3D_MT_object, bpy.types.VIEW3D_MT_edit_mesh)


def register_menus():
    for menu in MENUS:
        menu.append(_menu_entry)


def unregister_menus():
    for menu in MENUS:
        menu.remove(_menu_entry)


classes = (VIEW3D_PT_paragraph,)
