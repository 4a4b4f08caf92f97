#!/usr/bin/env python3
"""Render luch's caustic and gap scenes (scenes/caustic.toml, scenes/gap.toml) with
LuxCoreRender's BIDIRCPU engine through PyPI `pyluxcore`, for docs/converge.md,
"LuxCore BIDIRCPU (issue 16)".

    PY=$(benches/peers/install-luxcore.sh)
    $PY benches/peers/luxcore_scenes.py scenes/caustic.toml --width 128 --height 96 \
        --sampler SOBOL --spp 256 --seed 1 -o caustic_lux.exr [--json caustic_lux.json]

(named luxcore_scenes.py so that it does not shadow the `pyluxcore` module.)

The scene is read from the TOML with tomllib and translated key by key; anything the
translation does not know (another shape, material or integrator key) is an error naming the
key, not a silent approximation:

- `quad` (corner, edge1, edge2) -> a two-triangle mesh, winding so that the geometric normal
  is edge1 x edge2 (luch's front side).
- `sphere` -> a fine icosphere mesh with per-vertex normals equal to the exact sphere normals
  (LuxCore 2.x has no analytic sphere shape). The glass sphere is subdivided 7 times (327,680
  triangles, edges of about 0.5 degrees: the surface is within 1.8e-5 radii of the true sphere and
  the shading normal is interpolated from the exact vertex normals, so refraction, hence the
  caustic, sees a smooth sphere). Emitting spheres are subdivided 4 times and scaled so
  that the mesh's area equals 4 pi r^2 exactly (the emitted power is radiance x area; the
  inscribed icosphere alone would be 0.12 % short at that level).
- `diffuse` -> `matte` with kd = reflectance (LuxCore's matte is two-sided; the scenes' one-
  sided diffuse floor is seen and lit only from its front).
- `dielectric` -> `glass`, kr = kt = 1, interiorior = ior, exteriorior = ext_ior (LuxCore's
  glass uses the exact unpolarised dielectric Fresnel, FresnelTexture::CauchyEvaluate, no
  dispersion unless cauchyc is set).
- `emissive` -> `matte` with kd = 0 and emission = the radiance, gain 1, power and efficiency
  0 (so LuxCore does not normalise it: Material::UpdateEmittedFactor then uses the gain
  alone), theta 90 (a Lambertian emitter on the triangles' front side).
- camera -> `perspective` with lookat.orig/target/up. luch's fov is the vertical angle;
  LuxCore's `fieldofview` is the angle of the *longer* image side (its screen window is
  [-1, 1] along the longer side), so for these landscape films (128x96) it is converted:
  2 atan(tan(fov/2) w/h) (34 -> 44.36 degrees, 55 -> 69.53). Found by rendering: with the
  fov copied unconverted LuxCore's image was the central 3/4 of luch's, magnified.
- film: width x height, pixel filter NONE (each sample counts in the pixel it falls in: luch's
  box filter), output RGB (the raw linear radiance, eye- and light-traced parts merged; not
  RGB_IMAGEPIPELINE), written as float EXR by LuxCore itself.
- engine BIDIRCPU, path.maxdepth = light.maxdepth = --max-depth (luch's -1 = unlimited is
  mapped to 1024: Russian roulette ends paths long before), Russian roulette from
  depth rr_depth (luch counts bounces, LuxCore vertices; see --rr-depth), sampler RANDOM,
  SOBOL or METROPOLIS (BIDIRCPU + METROPOLIS is LuxCore's MLT), native threads --threads.
- background colour 0: no light other than the emitters.

Timing: user and system CPU of this process (resource.getrusage(RUSAGE_SELF), which counts
LuxCore's render threads) split into translate (importing pyluxcore, reading the TOML, making
the meshes in numpy: this script's work), start-up (DefineMesh, Scene.Parse, RenderConfig,
RenderSession and Start: LuxCore's scene compile, BVH, light distributions) and render
(Start's return to the halt), printed and written to --json. The halt conditions are checked
by polling UpdateStats() every --poll seconds (LuxCore evaluates batch.haltspp there), so a
render may overshoot its spp a little: `samples` is the count LuxCore reports.
"""
import argparse
import json
import math
import os
import resource
import sys
import time
import tomllib

import numpy as np


def _cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime, r.ru_stime


def icosphere(level):
    """Unit icosphere: vertices (V, 3) on the sphere, faces (F, 3) wound outward."""
    t = (1.0 + 5.0 ** 0.5) / 2.0
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0),
         (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
         (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
         (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
         (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, dtype=np.float64) / np.linalg.norm(p) for p in v]
    faces = f
    for _ in range(level):
        cache = {}

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        nf = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = nf
    V = np.array(verts)
    F = np.array(faces, dtype=np.int64)
    # wind every face outward (geometric normal along the centroid)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    flip = np.einsum("ij,ij->i", n, V[F].sum(axis=1)) < 0
    F[flip] = F[flip][:, [0, 2, 1]]
    return V, F


def mesh_area(V, F):
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    return 0.5 * np.linalg.norm(n, axis=1).sum()


def rgb(v, where):
    if isinstance(v, (int, float)):
        return (float(v),) * 3
    if isinstance(v, list) and len(v) == 3 and all(isinstance(x, (int, float)) for x in v):
        return tuple(float(x) for x in v)
    sys.exit(f"{where}: expected a number or [r, g, b], found {v!r}")


def vec3(v, where):
    if isinstance(v, list) and len(v) == 3 and all(isinstance(x, (int, float)) for x in v):
        return np.array(v, dtype=np.float64)
    sys.exit(f"{where}: expected [x, y, z], found {v!r}")


def fmt(t):
    return " ".join(f"{x:.9g}" for x in t)


def luxcore_fov(fov, width, height):
    """luch's fov is the vertical angle; LuxCore's perspective camera spans its screen window
    [-1, 1] along the *longer* image side (ProjectiveCamera::Update: for width >= height the
    window is [-1, 1] x [-h/w, h/w]), so its fieldofview is the longer side's angle."""
    if width <= height:
        return fov
    return math.degrees(2 * math.atan(math.tan(math.radians(fov) / 2) * width / height))


def luxcore_screen_window(width, height):
    """LuxCore's default screen window moved down by one pixel row.

    LuxCore's projective camera turns the film position (x, y) into the raster point
    (x, height - y - 1): a film row r shows the scene one pixel row higher than luch's
    row r (measured: a horizontal light edge at the image centre falls between rows 48|49
    in LuxCore, 47|48 in luch; columns agree). The window's vertical extent is 2 h/w over
    h rows (landscape), so one row is 2/w: lowering the window by that puts LuxCore's rows
    where luch's are."""
    if width >= height:
        x0, x1, y0, y1 = -1.0, 1.0, -height / width, height / width
        row = 2.0 / width
    else:
        x0, x1, y0, y1 = -width / height, width / height, -1.0, 1.0
        row = 2.0 / height
    return (x0, x1, y0 - row, y1 - row)


def translate(path, args):
    """luch TOML -> (list of 'key = value' scene lines, meshes {name: (V, F, N)}, info)."""
    with open(path, "rb") as fh:
        try:
            doc = tomllib.load(fh)
        except tomllib.TOMLDecodeError as e:
            sys.exit(f"{path}: {e}")
    known_top = {"film", "integrator", "camera", "background", "materials", "shapes"}
    for k in doc:
        if k not in known_top:
            sys.exit(f"{path}: [{k}] has no LuxCore translation here")
    lines = []
    meshes = {}
    info = {}
    cam = doc.get("camera") or sys.exit(f"{path}: [camera] missing")
    for k in cam:
        if k not in ("eye", "look_at", "up", "fov"):
            sys.exit(f"{path}: camera.{k} has no LuxCore translation here")
    lines += [
        'scene.camera.type = "perspective"',
        f"scene.camera.lookat.orig = {fmt(vec3(cam['eye'], f'{path}: camera.eye'))}",
        f"scene.camera.lookat.target = {fmt(vec3(cam['look_at'], f'{path}: camera.look_at'))}",
        f"scene.camera.up = {fmt(vec3(cam.get('up', [0, 1, 0]), f'{path}: camera.up'))}",
        f"scene.camera.fieldofview = {luxcore_fov(float(cam['fov']), args.width, args.height):.9g}",
        f"scene.camera.screenwindow = {fmt(luxcore_screen_window(args.width, args.height))}",
    ]
    bg = doc.get("background", {})
    for k, v in bg.items():
        if k != "color" or rgb(v, f"{path}: background.color") != (0.0, 0.0, 0.0):
            sys.exit(f"{path}: background.{k} = {v!r}: only a black background is translated")
    mats = doc.get("materials", {})
    emitting = set()
    for name, m in mats.items():
        w = f"{path}: materials.{name}"
        ty = m.get("type")
        keys = set(m) - {"type", "two_sided"}
        pre = f"scene.materials.{name}"
        if ty == "diffuse":
            lines += [f'{pre}.type = "matte"', f"{pre}.kd = {fmt(rgb(m['reflectance'], w + '.reflectance'))}"]
            keys -= {"reflectance"}
        elif ty == "dielectric":
            lines += [f'{pre}.type = "glass"', f"{pre}.kr = 1 1 1", f"{pre}.kt = 1 1 1",
                      f"{pre}.interiorior = {float(m['ior']):.9g}",
                      f"{pre}.exteriorior = {float(m.get('ext_ior', 1.0)):.9g}"]
            keys -= {"ior", "ext_ior"}
        elif ty == "emissive":
            lines += [f'{pre}.type = "matte"', f"{pre}.kd = 0 0 0"]
        else:
            sys.exit(f"{w}.type = {ty!r} has no LuxCore translation here")
        if "emission" in m:
            e = rgb(m["emission"], w + ".emission")
            lines += [f"{pre}.emission = {fmt(e)}", f"{pre}.emission.gain = 1 1 1",
                      f"{pre}.emission.power = 0", f"{pre}.emission.efficency = 0",
                      f"{pre}.emission.theta = 90"]
            emitting.add(name)
            keys -= {"emission"}
        if keys:
            sys.exit(f"{w}.{sorted(keys)[0]} has no LuxCore translation here")
    for i, s in enumerate(doc.get("shapes", [])):
        w = f"{path}: shapes[{i}] ({s.get('name', '')})"
        mat = s.get("material")
        if mat not in mats:
            sys.exit(f"{w}.material = {mat!r}: not a material of the file")
        ty = s.get("type")
        if ty == "quad":
            c = vec3(s["corner"], w + ".corner")
            e1 = vec3(s["edge1"], w + ".edge1")
            e2 = vec3(s["edge2"], w + ".edge2")
            V = np.array([c, c + e1, c + e1 + e2, c + e2])
            F = np.array([[0, 1, 2], [0, 2, 3]])
            n = np.cross(e1, e2)
            N = np.tile(n / np.linalg.norm(n), (4, 1))
            extra = set(s) - {"name", "type", "material", "corner", "edge1", "edge2"}
        elif ty == "sphere":
            ctr = vec3(s["center"], w + ".center")
            r = float(s["radius"])
            level = args.emitter_level if mat in emitting else args.sphere_level
            U, F = icosphere(level)
            scale = r
            if mat in emitting:
                # the emitted power is radiance x area: match the true sphere's area
                scale = r * math.sqrt(4 * math.pi / mesh_area(U, F))
            V = ctr + scale * U
            N = U.copy()
            info[f"shape{i}"] = {"triangles": int(len(F)), "level": level,
                                 "area_ratio": float(mesh_area(V, F) / (4 * math.pi * r * r))}
            extra = set(s) - {"name", "type", "material", "center", "radius"}
        else:
            sys.exit(f"{w}.type = {ty!r} has no LuxCore translation here")
        if extra:
            sys.exit(f"{w}.{sorted(extra)[0]} has no LuxCore translation here")
        mname = f"mesh{i}"
        meshes[mname] = (V, F, N)
        lines += [f"scene.objects.obj{i}.shape = {mname}", f"scene.objects.obj{i}.material = {mat}"]
    integ = doc.get("integrator", {})
    for k in integ:
        if k not in ("type", "max_depth", "rr_depth"):
            sys.exit(f"{path}: integrator.{k} has no LuxCore translation here")
    info["max_depth"] = integ.get("max_depth", -1)
    info["rr_depth"] = integ.get("rr_depth", 5)
    return lines, meshes, info


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--height", type=int, default=96)
    ap.add_argument("--sampler", default="SOBOL", choices=["RANDOM", "SOBOL", "METROPOLIS"])
    ap.add_argument("--spp", type=int, help="halt at this many samples per pixel")
    ap.add_argument("--time", type=float, help="halt after this many seconds (LuxCore's clock)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--max-depth", type=int, default=None,
                    help="path.maxdepth and light.maxdepth (default: the file's; -1 -> 1024)")
    ap.add_argument("--rr-depth", type=int, default=None,
                    help="Russian roulette start, path and light (default: the file's rr_depth)")
    ap.add_argument("--sphere-level", type=int, default=7, help="icosphere subdivisions")
    ap.add_argument("--emitter-level", type=int, default=4, help="icosphere subdivisions, emitters")
    ap.add_argument("--engine", default="BIDIRCPU", help="BIDIRCPU (default) or PATHCPU")
    ap.add_argument("--light-strategy", default="POWER",
                    help="LuxCore's lightstrategy.type (POWER: a triangle of the emitting meshes "
                    "in proportion to its power, here its area)")
    ap.add_argument("--poll", type=float, default=0.02,
                    help="seconds between UpdateStats() calls (halt checks)")
    ap.add_argument("-o", "--out", required=True, help="output EXR")
    ap.add_argument("--json", help="write timings and stats here")
    ap.add_argument("--verbose", action="store_true", help="LuxCore's log on stderr")
    a = ap.parse_args()
    if (a.spp is None) == (a.time is None):
        sys.exit("give exactly one of --spp N and --time S")

    cpu0 = _cpu()
    wall0 = time.time()
    import pyluxcore  # noqa: E402  (after the CPU mark: its import is start-up)

    # LuxCore's own log goes to stdout (the JSON result is the one line starting with "{");
    # with --verbose it is shown, else silenced by a Python handler.
    pyluxcore.Init() if a.verbose else pyluxcore.Init(lambda msg: None)
    lines, meshes, info = translate(a.scene, a)
    md = info["max_depth"] if a.max_depth is None else a.max_depth
    md = 1024 if md < 0 else md
    rr = info["rr_depth"] if a.rr_depth is None else a.rr_depth

    cpu_t = _cpu()  # translation and meshes done: what follows is LuxCore's start-up
    scene = pyluxcore.Scene()
    for name, (V, F, N) in meshes.items():
        scene.DefineMesh(name, [tuple(p) for p in V.astype(np.float32).tolist()],
                         [tuple(f) for f in F.tolist()],
                         [tuple(n) for n in N.astype(np.float32).tolist()], None, None, None)
    props = pyluxcore.Properties()
    for ln in lines:
        k, v = ln.split(" = ", 1)
        props.SetFromString(f"{k} = {v}\n")
    scene.Parse(props)

    out = os.path.abspath(a.out)
    cfg = [
        f"renderengine.type = {a.engine}",
        f"renderengine.seed = {a.seed}",
        f"sampler.type = {a.sampler}",
        f"native.threads.count = {a.threads}",
        f"path.maxdepth = {md}",
        f"light.maxdepth = {md}",
        f"path.pathdepth.total = {md}",  # PATHCPU's depths (BIDIRCPU ignores them)
        f"path.pathdepth.diffuse = {md}",
        f"path.pathdepth.glossy = {md}",
        f"path.pathdepth.specular = {md}",
        f"path.russianroulette.depth = {rr}",
        f"light.russianroulette.depth = {rr}",
        f"film.width = {a.width}",
        f"film.height = {a.height}",
        "film.filter.type = NONE",
        "film.imagepipelines.0.0.type = TONEMAP_LINEAR",
        "film.imagepipelines.0.0.scale = 1",
        "film.outputs.0.type = RGB",
        f'film.outputs.0.filename = "{out}"',
        f"lightstrategy.type = {a.light_strategy}",
        "batch.haltthreshold = -1",
        f"batch.haltspp = {a.spp or 0}",
        f"batch.halttime = {a.time or 0}",
        "scene.epsilon.min = 1e-5",
        "scene.epsilon.max = 0.1",
    ]
    cprops = pyluxcore.Properties()
    for ln in cfg:
        cprops.SetFromString(ln + "\n")
    config = pyluxcore.RenderConfig(cprops, scene)
    session = pyluxcore.RenderSession(config)
    session.Start()
    cpu1 = _cpu()
    wall1 = time.time()
    # The halt conditions (batch.haltspp, batch.halttime) are evaluated in UpdateStats(): poll.
    while True:
        time.sleep(a.poll)
        session.UpdateStats()
        if session.HasDone():
            break
    session.Stop()
    cpu2 = _cpu()
    wall2 = time.time()
    st = session.GetStats()
    film = session.GetFilm()
    w, h = film.GetWidth(), film.GetHeight()
    buf = np.zeros(w * h * 3, dtype=np.float32)
    film.GetOutputFloat(pyluxcore.FilmOutputType.RGB, buf)
    img = buf.reshape(h, w, 3)
    film.SaveOutput(out, pyluxcore.FilmOutputType.RGB, pyluxcore.Properties())
    res = {
        "scene": a.scene, "engine": a.engine, "sampler": a.sampler, "seed": a.seed,
        "spp_requested": a.spp, "time_requested": a.time, "threads": a.threads,
        "max_depth": md, "rr_depth": rr,
        "translate_user_s": cpu_t[0] - cpu0[0],
        "startup_user_s": cpu1[0] - cpu_t[0], "startup_sys_s": cpu1[1] - cpu_t[1],
        "render_user_s": cpu2[0] - cpu1[0], "render_sys_s": cpu2[1] - cpu1[1],
        "startup_wall_s": wall1 - wall0, "render_wall_s": wall2 - wall1,
        "pass": int(st.Get("stats.renderengine.pass").GetInt()),
        "samples": float(st.Get("stats.renderengine.total.samplecount").GetFloat()),
        "luxcore_time_s": float(st.Get("stats.renderengine.time").GetFloat()),
        "image_mean": [float(x) for x in img.reshape(-1, 3).mean(axis=0)],
        "mesh_info": info,
        "out": out,
    }
    print(json.dumps(res))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=1)


if __name__ == "__main__":
    main()
    # pyluxcore 2.11.2 can abort at interpreter teardown ("free(): invalid pointer",
    # probably its bundled tbbmalloc_proxy): everything is written, so leave without it.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
