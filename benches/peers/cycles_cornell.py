#!/usr/bin/env python3
"""Render the shared Cornell box with Blender's Cycles and measure time against error.

Builds the scene of `cornell_box.json` (../shared/data/cornell) exactly in Blender 5.0.1 (PyPI
`bpy`, installed by install-cycles.sh beside this file into its own venv; this script re-runs
itself there): every triangle as a flat-shaded mesh, the RGB diffuse reflectances as Diffuse
BSDFs (linear colours), the area light as an Emission shader of strength 1 and colour = the
radiance (Cycles' emission strength 1 is radiance 1) added to its white diffuse, one-sided as
in Mitsuba (its back face is black: a mix by Geometry > Backfacing), the pinhole camera (eye,
look direction -z, up +y, vertical field of view), a black world. Cycles is set up for a fair
comparison as ../shared/PEERS.md says: CPU, denoising off, adaptive sampling off, no clamping
(direct and indirect 0), filter glossy 0, light threshold 0, a 1-pixel box pixel filter,
1024 bounces of every kind (unlimited in effect; Cycles applies its own Russian roulette),
fixed thread count, the Standard view transform and a float EXR written linear.
Its default sampler (low-discrepancy, tabulated Sobol) is kept: that is what Cycles is.

For each sample count it renders once after a 1-spp warm-up (kernel loading and scene sync
are not timed twice), writes the EXR, and reports wall seconds of `bpy.ops.render.render`,
Msamples/s and the error against the reference EXR (RMSE, relMSE = mean((img-ref)^2 /
(ref^2 + 0.01)), MAE): a table, and rows appended to a CSV with the columns of
`luch converge --csv` (renderer "cycles").

    python3 benches/peers/cycles_cornell.py --spp 64,256 --threads 2 --csv /tmp/cornell_cycles.csv
"""

import argparse
import datetime
import json
import math
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
SHARED = os.path.join(os.path.dirname(REPO), "shared", "data", "cornell")
REL_EPS = 0.01
# The CSV columns of `luch converge --csv` (src/report/csv.rs), as mitsuba.py writes them.
CSV_COLUMNS = [
    "renderer", "variant", "scene", "width", "height", "spp", "threads", "seed", "seconds",
    "msamples_per_s", "mrays_per_s", "mse", "rmse", "relmse", "mae", "date",
]


def ensure_venv():
    """Re-exec inside the Cycles venv (install-cycles.sh makes it) unless already there."""
    try:
        import bpy  # noqa: F401
        return
    except ImportError:
        pass
    out = subprocess.run(["bash", os.path.join(HERE, "install-cycles.sh")], check=True,
                         capture_output=True, text=True).stdout.strip().splitlines()
    py = out[-1]
    os.execv(py, [py, os.path.abspath(__file__), *sys.argv[1:]])


def fail(msg):
    print(f"cycles_cornell.py: {msg}", file=sys.stderr)
    sys.exit(2)


def build_scene(desc, width, height):
    import bpy
    bpy.ops.wm.read_factory_settings(use_empty=True)
    # The factory reset leaves add-ons off, Cycles among them. (This file must not be named
    # cycles.py: the add-on is the module `cycles`.)
    import addon_utils
    addon_utils.enable("cycles", default_set=True)
    scene = bpy.context.scene
    mats = {}

    def node_material(name):
        m = bpy.data.materials.new(name)
        m.use_nodes = True
        nt = m.node_tree
        nt.nodes.clear()
        return m, nt, nt.nodes.new("ShaderNodeOutputMaterial")

    def lambert(nt, rgb):
        bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
        bsdf.inputs["Color"].default_value = (*rgb, 1.0)
        bsdf.inputs["Roughness"].default_value = 0.0  # Lambertian (not Oren-Nayar)
        return bsdf

    def diffuse_material(name, rgb):
        m, nt, out = node_material(name)
        nt.links.new(lambert(nt, rgb).outputs["BSDF"], out.inputs["Surface"])
        return m

    for name, m in desc["materials"].items():
        if m["type"] != "diffuse":
            fail(f"material {name}: only diffuse is mapped, not {m['type']}")
        mats[name] = diffuse_material(name, m["reflectance_rgb"])

    def light_material(name, rgb, radiance):
        # Front: emission (radiance) + the white diffuse; back: black, as Mitsuba's one-sided
        # area emitter and BSDF.
        m, nt, out = node_material(name)
        em = nt.nodes.new("ShaderNodeEmission")
        em.inputs["Color"].default_value = (*radiance, 1.0)
        em.inputs["Strength"].default_value = 1.0
        add = nt.nodes.new("ShaderNodeAddShader")
        nt.links.new(em.outputs["Emission"], add.inputs[0])
        nt.links.new(lambert(nt, rgb).outputs["BSDF"], add.inputs[1])
        geo = nt.nodes.new("ShaderNodeNewGeometry")
        mix = nt.nodes.new("ShaderNodeMixShader")
        nt.links.new(geo.outputs["Backfacing"], mix.inputs["Fac"])
        nt.links.new(add.outputs["Shader"], mix.inputs[1])
        nt.links.new(lambert(nt, (0.0, 0.0, 0.0)).outputs["BSDF"], mix.inputs[2])
        nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
        return m

    for s in desc["shapes"]:
        if s["type"] != "triangles":
            fail(f"shape {s['name']}: only triangles are mapped")
        mesh = bpy.data.meshes.new(s["name"])
        mesh.from_pydata([tuple(v) for v in s["vertices"]], [], [tuple(t) for t in s["triangles"]])
        mesh.update()
        for p in mesh.polygons:
            p.use_smooth = False
        base = desc["materials"][s["material"]]["reflectance_rgb"]
        if s.get("emitter"):
            e = s["emitter"]
            if e["type"] != "area":
                fail(f"shape {s['name']}: emitter {e['type']} is not mapped")
            mesh.materials.append(light_material(s["name"] + "_light", base, e["radiance_rgb"]))
        else:
            mesh.materials.append(mats[s["material"]])
        obj = bpy.data.objects.new(s["name"], mesh)
        scene.collection.objects.link(obj)

    # Camera: Blender's camera looks along its local -z with +y up. The scene's camera looks
    # from eye towards target with up; build the rotation from that frame.
    import mathutils
    c = desc["camera"]
    eye = mathutils.Vector(c["eye"])
    fwd = (mathutils.Vector(c["target"]) - eye).normalized()
    up = mathutils.Vector(c["up"])
    right = fwd.cross(up).normalized()
    true_up = right.cross(fwd)
    rot = mathutils.Matrix((right, true_up, -fwd)).transposed()
    cam_data = bpy.data.cameras.new("camera")
    cam_data.sensor_fit = "VERTICAL" if c.get("fov_axis", "vertical").startswith("vert") else "HORIZONTAL"
    cam_data.lens_unit = "FOV"
    cam_data.angle = math.radians(c["fov_deg"])
    cam_data.clip_start = c.get("near_clip", 0.001)
    cam_data.clip_end = c.get("far_clip", 100.0)
    cam = bpy.data.objects.new("camera", cam_data)
    cam.matrix_world = mathutils.Matrix.Translation(eye) @ rot.to_4x4()
    scene.collection.objects.link(cam)
    scene.camera = cam

    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    bg = world.node_tree.nodes.get("Background")
    bg.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    bg.inputs["Strength"].default_value = 0.0
    scene.world = world

    r = scene.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y = width, height
    r.resolution_percentage = 100
    r.film_transparent = False
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_depth = "32"
    r.image_settings.color_mode = "RGB"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    cy = scene.cycles
    cy.device = "CPU"
    cy.use_denoising = False
    cy.use_adaptive_sampling = False
    cy.sample_clamp_direct = 0.0
    cy.sample_clamp_indirect = 0.0
    cy.blur_glossy = 0.0
    cy.light_sampling_threshold = 0.0
    cy.pixel_filter_type = "BOX"
    cy.filter_width = 1.0
    for k in ("max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces",
              "volume_bounces", "transparent_max_bounces"):
        setattr(cy, k, 1024)
    cy.caustics_reflective = True
    cy.caustics_refractive = True
    if hasattr(cy, "use_guiding"):
        cy.use_guiding = False
    return scene


def load_exr(path):
    """An EXR as a float array, row 0 = top (Blender's pixel buffer is bottom row first)."""
    import bpy
    import numpy as np
    img = bpy.data.images.load(path, check_existing=False)
    img.colorspace_settings.name = "Non-Color"
    w, h = img.size
    px = np.array(img.pixels[:], dtype=np.float32).reshape(h, w, img.channels)
    bpy.data.images.remove(img)
    return px[::-1, :, :3].copy()


def main():
    ensure_venv()
    import bpy
    import numpy as np
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scene-file", default=os.path.join(SHARED, "cornell_box.json"))
    p.add_argument("--reference", default=os.path.join(SHARED, "cornell_box_ref.exr"))
    p.add_argument("--spp", default="64", help="comma-separated sample counts")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", default="/tmp/luch-cycles", help="directory for the EXRs")
    p.add_argument("--csv", help="append one row per render (luch converge's columns)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = p.parse_args([a for a in sys.argv[1:]])
    for f in (args.scene_file, args.reference):
        if not os.path.exists(f):
            fail(f"{f}: not found (the shared data lives in ../shared/data beside the repository)")
    desc = json.load(open(args.scene_file))
    w, h = desc["image"]["width"], desc["image"]["height"]
    scene = build_scene(desc, w, h)
    scene.render.threads_mode = "FIXED"
    scene.render.threads = args.threads
    scene.cycles.seed = args.seed
    ref = load_exr(os.path.abspath(args.reference))
    if ref.shape[:2] != (h, w):
        fail(f"{args.reference}: {ref.shape[1]}x{ref.shape[0]}, the scene is {w}x{h}")
    os.makedirs(args.out, exist_ok=True)
    # Warm-up: kernels, scene sync.
    scene.cycles.samples = 1
    scene.render.filepath = os.path.join(args.out, "warmup.exr")
    bpy.ops.render.render(write_still=True)
    rows = []
    for spp in [int(x) for x in args.spp.split(",")]:
        scene.cycles.samples = spp
        path = os.path.join(args.out, f"cornell_cycles_{spp}.exr")
        scene.render.filepath = path
        t0 = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        seconds = time.perf_counter() - t0
        img = load_exr(path)
        d = img.astype(np.float64) - ref
        mse = float(np.mean(d * d))
        rows.append({
            "renderer": "cycles", "variant": f"cycles-{bpy.app.version_string}-cpu",
            "scene": desc.get("name", "cornell_box"), "width": w, "height": h, "spp": spp,
            "threads": args.threads, "seed": args.seed, "seconds": seconds,
            "msamples_per_s": w * h * spp / seconds / 1e6, "mrays_per_s": "",
            "mse": mse, "rmse": math.sqrt(mse),
            "relmse": float(np.mean(d * d / (ref.astype(np.float64) ** 2 + REL_EPS))),
            "mae": float(np.mean(np.abs(d))),
            "mean_ratio": float(img.mean() / ref.mean()),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        })
    print(f"{'spp':>6} {'seconds':>9} {'Msamples/s':>11} {'RMSE':>10} {'relMSE':>10} "
          f"{'MAE':>10} {'1/(MSE*s)':>10} {'mean/ref':>9}")
    for r in rows:
        print(f"{r['spp']:>6} {r['seconds']:>9.2f} {r['msamples_per_s']:>11.3f} {r['rmse']:>10.5f} "
              f"{r['relmse']:>10.3e} {r['mae']:>10.5f} {1 / (r['mse'] * r['seconds']):>10.1f} "
              f"{r['mean_ratio']:>9.4f}")
    if args.json:
        print(json.dumps(rows, indent=1))
    if args.csv:
        new = not os.path.exists(args.csv) or os.path.getsize(args.csv) == 0
        with open(args.csv, "a") as f:
            if new:
                f.write(",".join(CSV_COLUMNS) + "\n")
            for r in rows:
                f.write(",".join(repr(r[c]) if isinstance(r[c], float) else str(r[c])
                                 for c in CSV_COLUMNS) + "\n")


if __name__ == "__main__":
    main()
