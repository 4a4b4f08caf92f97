#!/usr/bin/env python3
"""Render a glTF file with Blender's Cycles as a reference for luch (issue 14, glTF done-when).

    /tmp/luch-cycles-venv/bin/python benches/peers/cycles_gltf.py SCENE.glb OUT_PREFIX \
        [--width 160] [--height 120] [--spp 512] [--passes 8] [--max-depth 8]

Writes OUT_PREFIX_mean.npy (float32 H×W×3, top row first: the mean of `passes` independent
renders of `spp` samples each, linear Rec.709 RGB as Blender reads its passes back),
OUT_PREFIX_var.npy (the variance of that mean, from the spread of the passes), OUT_PREFIX.exr
(the mean, for viewing: Blender 5 writes EXRs that the `image` crate reads in another colour
space, so tests read the .npy files) and OUT_PREFIX.json (settings, times).

The file is imported with `bpy.ops.import_scene.gltf`; Cycles is set up as ../shared/PEERS.md
("Cycles") says for a fair comparison: denoising off, adaptive sampling off, clamps 0, filter
glossy 0, light threshold 0, 1-px box pixel filter, all bounce limits = max_depth − 2 (luch's
--max-depth counts path segments as Mitsuba does: 2 is direct light only, Cycles' 0 bounces),
caustics on. Emission is made one-sided (Cycles' mesh lights emit from both sides; glTF's
single-sided emitters do not: the strength is multiplied by 1 − Backfacing). Principled BSDFs
use single-scattering GGX (the importer leaves Blender's default multiscatter GGX; luch's
microfacets are single-scattering). The world is black.
"""
import argparse
import json
import os
import sys
import time

import bpy
import numpy as np


def setup(args):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=os.path.abspath(args.scene))
    scene = bpy.context.scene
    cams = [o for o in scene.objects if o.type == "CAMERA"]
    if not cams:
        sys.exit(f"{args.scene}: no camera")
    scene.camera = cams[0]
    r = scene.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y, r.resolution_percentage = args.width, args.height, 100
    r.film_transparent = False
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_depth = "32"
    r.image_settings.exr_codec = "ZIP"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    c = scene.cycles
    c.device = "CPU"
    c.samples = args.spp
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.blur_glossy = 0.0
    c.light_sampling_threshold = 0.0
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    b = max(args.max_depth - 2, 0)
    c.max_bounces = b
    c.diffuse_bounces = b
    c.glossy_bounces = b
    c.transmission_bounces = b
    c.volume_bounces = b
    c.transparent_max_bounces = 64
    c.caustics_reflective = True
    c.caustics_refractive = True
    r.threads_mode = "FIXED"
    r.threads = args.threads
    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    bg = world.node_tree.nodes.get("Background")
    bg.inputs["Color"].default_value = (0, 0, 0, 1)
    bg.inputs["Strength"].default_value = 0.0
    scene.world = world
    for mat in bpy.data.materials:
        if not mat.use_nodes:
            continue
        nt = mat.node_tree
        for node in list(nt.nodes):
            if node.type != "BSDF_PRINCIPLED":
                continue
            node.distribution = "GGX"
            strength = node.inputs["Emission Strength"]
            if strength.is_linked or strength.default_value == 0.0:
                continue
            geo = nt.nodes.new("ShaderNodeNewGeometry")
            front = nt.nodes.new("ShaderNodeMath")
            front.operation = "SUBTRACT"
            front.inputs[0].default_value = 1.0
            nt.links.new(geo.outputs["Backfacing"], front.inputs[1])
            mul = nt.nodes.new("ShaderNodeMath")
            mul.operation = "MULTIPLY"
            mul.inputs[0].default_value = strength.default_value
            nt.links.new(front.outputs[0], mul.inputs[1])
            nt.links.new(mul.outputs[0], strength)
    return scene


def render_pass(scene, seed, path):
    scene.cycles.seed = seed
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path)
    w, h = img.size
    px = np.array(img.pixels[:], dtype=np.float64).reshape(h, w, 4)[::-1, :, :3]
    bpy.data.images.remove(img)
    return px


def write_exr(path, rgb):
    h, w, _ = rgb.shape
    img = bpy.data.images.new("out", w, h, float_buffer=True, alpha=True)
    rgba = np.ones((h, w, 4), dtype=np.float32)
    rgba[..., :3] = rgb
    img.pixels[:] = rgba[::-1].ravel()
    img.filepath_raw = path
    img.file_format = "OPEN_EXR"
    img.save()
    bpy.data.images.remove(img)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("scene")
    p.add_argument("out")
    p.add_argument("--width", type=int, default=160)
    p.add_argument("--height", type=int, default=120)
    p.add_argument("--spp", type=int, default=512)
    p.add_argument("--passes", type=int, default=8)
    p.add_argument("--max-depth", type=int, default=8)
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    scene = setup(args)
    passes, times = [], []
    for k in range(args.passes):
        t0 = time.time()
        passes.append(render_pass(scene, 1 + k, f"{args.out}_pass{k}.exr"))
        times.append(time.time() - t0)
        os.remove(f"{args.out}_pass{k}.exr")
        print(f"pass {k}: {times[-1]:.1f} s", flush=True)
    stack = np.stack(passes)
    mean = stack.mean(axis=0)
    var = stack.var(axis=0, ddof=1) / args.passes
    write_exr(args.out + ".exr", mean)
    np.save(args.out + "_mean.npy", mean.astype(np.float32))
    np.save(args.out + "_var.npy", var.astype(np.float32))
    with open(args.out + ".json", "w") as f:
        json.dump({"scene": os.path.basename(args.scene), "renderer": "Blender Cycles "
                   + bpy.app.version_string, "width": args.width, "height": args.height,
                   "spp": args.spp * args.passes, "passes": args.passes,
                   "max_depth": args.max_depth, "threads": args.threads,
                   "seconds": sum(times), "mean_rgb": mean.reshape(-1, 3).mean(axis=0).tolist()},
                  f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
