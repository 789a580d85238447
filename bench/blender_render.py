"""One vkvol absorption scene rendered by Blender's Cycles, run by a Python that has `bpy`
(PyPI's bpy 5.0.1 is for CPython 3.11): bench/blender_compare.py drives it.

    BPY_PYTHON bench/blender_render.py SPEC.json

SPEC.json: {"vdb": path, "density": scale, "eye", "target", "up": 3-vectors, "fov_y_deg",
"width", "height", "background": rgb, "threads": n, "renders": [{"out": EXR path, "samples": n,
"biased": bool, "step_rate": r}, ...]}. Prints one JSON line: the seconds from the start of
the process to each render's start and end, so the caller has both the warm render times and
the whole process.

The scene is vkvol's "absorption" mode: rgb = T x background. vkvol is y-up, Blender z-up,
and both put the VDB's own world coordinates in their world, so the camera is placed with the
same numbers and vkvol's up vector. The density grid times `density` is the absorption
coefficient per unit length (Volume Absorption with a black colour: sigma_a = density); the
background is the world's colour at strength 1, seen through the volume by camera rays. Colour
management is off (Standard, exposure 0, gamma 1), the EXR is linear float, and the pixel
filter is a box 0.01 pixels wide: pixel centres, as vkvol and its fp64 reference sample them.
"""

from __future__ import annotations

import time

STARTED = time.perf_counter()

import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402

import bpy  # noqa: E402
from mathutils import Matrix, Vector  # noqa: E402

IMPORTED = time.perf_counter()


def _camera(spec: dict) -> bpy.types.Object:
    data = bpy.data.cameras.new("camera")
    data.sensor_fit = "VERTICAL"
    data.angle_y = math.radians(spec["fov_y_deg"])
    data.clip_start = 1e-3
    camera = bpy.data.objects.new("camera", data)
    eye, target, up = (Vector(spec[k]) for k in ("eye", "target", "up"))
    forward = (target - eye).normalized()
    right = forward.cross(up).normalized()
    true_up = right.cross(forward)
    # Blender's camera looks down its local -Z with +Y up.
    rotation = Matrix((right, true_up, -forward)).transposed()
    camera.matrix_world = Matrix.Translation(eye) @ rotation.to_4x4()
    return camera


def _volume(spec: dict) -> bpy.types.Object:
    volume = bpy.data.volumes.new("smoke")
    volume.filepath = spec["vdb"]
    obj = bpy.data.objects.new("smoke", volume)
    material = bpy.data.materials.new("absorption")
    material.use_nodes = True
    nodes, links = material.node_tree.nodes, material.node_tree.links
    nodes.clear()
    output = nodes.new("ShaderNodeOutputMaterial")
    attribute = nodes.new("ShaderNodeAttribute")
    attribute.attribute_name = "density"
    scale = nodes.new("ShaderNodeMath")
    scale.operation = "MULTIPLY"
    scale.inputs[1].default_value = spec["density"]
    absorb = nodes.new("ShaderNodeVolumeAbsorption")
    absorb.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    links.new(attribute.outputs["Fac"], scale.inputs[0])
    links.new(scale.outputs[0], absorb.inputs["Density"])
    links.new(absorb.outputs[0], output.inputs["Volume"])
    obj.data.materials.append(material)
    return obj


def _world(spec: dict) -> bpy.types.World:
    world = bpy.data.worlds.new("background")
    world.use_nodes = True
    background = world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (*spec["background"], 1.0)
    background.inputs["Strength"].default_value = 1.0
    return world


def main() -> None:
    with open(sys.argv[1], encoding="utf-8") as file:
        spec = json.load(file)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.render.threads_mode = "FIXED"
    scene.render.threads = spec["threads"]
    scene.render.resolution_x = spec["width"]
    scene.render.resolution_y = spec["height"]
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.cycles.pixel_filter_type = "BOX"
    scene.cycles.filter_width = 0.01
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.max_bounces = 0  # camera rays only: transmittance, no scattering
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.image_settings.exr_codec = "ZIP"
    scene.world = _world(spec)
    camera = _camera(spec)
    scene.collection.objects.link(camera)
    scene.camera = camera
    scene.collection.objects.link(_volume(spec))
    times = []
    for render in spec["renders"]:
        scene.cycles.samples = render["samples"]
        scene.cycles.volume_biased = render["biased"]
        scene.cycles.volume_step_rate = render["step_rate"]
        scene.render.filepath = render["out"]
        start = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        times.append({"start": start - STARTED, "end": time.perf_counter() - STARTED})
    print(json.dumps({"imported": IMPORTED - STARTED, "renders": times}), flush=True)


if __name__ == "__main__":
    main()
