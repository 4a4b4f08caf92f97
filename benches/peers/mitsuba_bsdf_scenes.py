#!/usr/bin/env python3
"""Write the one-object Mitsuba 3 scenes of issue 13 to tests/data/mitsuba/NAME.xml.

(And the files they use: meshes/pyramid_uv.obj and, for the `bitmap_*` scenes of issue 14,
the small images in textures/, written with the standard library.)

Every file has the same layout and differs only in the object (and, for `spectrum`, in how the
colours are given), so a mismatch with Mitsuba points at the one plugin the file is about:

- camera: `perspective`, fov 40 (Mitsuba's default fov_axis "x"), `to_world` `lookat` from
  (0, 2.2, 6.5) at (0, 0.8, 0); `hdrfilm` 64x48 with a `box` rfilter (Mitsuba's default radius
  0.5: one pixel) and sample_border off (default); `independent` sampler with `$spp` samples
  (`<default name="spp" value="64"/>`, so `mi.load_file(path, spp=N)` and luch's `$param`
  substitution set it);
- integrator `path` with `max_depth` 6 (Mitsuba counts the camera ray's vertex as depth 1: 6 is
  direct light plus 4 more bounces) and the default `rr_depth` 5;
- floor: a `rectangle` scaled 4 (8x8) rotated -90 deg about x so its normal is +y, at y = 0,
  diffuse 0.5 grey;
- light: one `rectangle` area emitter of 1.5x1.5 at (3, 5, 2) facing (0, 1, 0) (`lookat` maps the
  rectangle's +z normal, its emitting side, onto the direction to the target), radiance 30,
  with an explicit black diffuse BSDF so that it reflects nothing (a shape without a BSDF gets
  Mitsuba's default diffuse 0.5: see facts.json);
- object: a unit sphere at (0, 1, 0) resting on the floor, except the `twosided` case (a tilted
  rectangle seen from its back side) and the shape cases (`disk`, `cylinder`, `cube`);
- ids: the sensor is "camera", the shapes "floor", "light" and "object" (Mitsuba's traverse
  names parameters by them: facts.json scene_parameters);
- nothing else: no constant emitter (the background is black), so every pixel that sees no
  surface is exactly 0.

The light sits to the right of and behind the camera (+x): a mirrored image in the loader
shows as a wrong reference, not a symmetric coincidence. Run with any python3 (no Mitsuba
needed): `python3 benches/peers/mitsuba_bsdf_scenes.py [--out-dir DIR]`.
"""

import argparse
import math
import os
import struct
import textwrap
import zlib

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT_DIR = os.path.join(REPO, "tests", "data", "mitsuba")

HEADER = """<?xml version="1.0" encoding="utf-8"?>
<!-- luch issue 13, one-object BSDF scene "{name}" (written by benches/peers/mitsuba_bsdf_scenes.py;
     reference: ref/{name}.exr by benches/peers/mitsuba_bsdf_refs.py).
{what}
     Shared layout: camera at (0,2.2,6.5) looking at (0,0.8,0), fov 40 (x), 64x48 box filter;
     path integrator max_depth 6; 8x8 grey (0.5) diffuse floor at y=0; one 1.5x1.5 area light
     at (3,5,2) facing (0,1,0); no environment light. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="6"/>
{integrator_extra}    </integrator>

    <sensor type="perspective" id="camera">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 2.2, 6.5" target="0, 0.8, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="64"/>
            <integer name="height" value="48"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <!-- floor: rectangle [-1,1]^2 in z=0 with normal +z, scaled to 8x8, turned to normal +y -->
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <scale value="4"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse">
            {floor_reflectance}
        </bsdf>
    </shape>

{light}"""

# The area light every case has unless it names another light.
AREA_LIGHT = """    <!-- light: emits from its +z side only; lookat turns +z toward the target -->
    <shape type="rectangle" id="light">
        <transform name="to_world">
            <scale value="0.75"/>
            <lookat origin="3, 5, 2" target="0, 1, 0" up="0, 1, 0"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0, 0, 0"/>
        </bsdf>
        <emitter type="area">
            {radiance}
        </emitter>
    </shape>

"""

FLOOR_RGB = '<rgb name="reflectance" value="0.5, 0.5, 0.5"/>'
RADIANCE_RGB = '<rgb name="radiance" value="30, 30, 30"/>'

SPHERE = """    <shape type="sphere" id="object">
        <point name="center" x="0" y="1" z="0"/>
        <float name="radius" value="1"/>
{bsdf}
    </shape>
"""


def indent(text, n):
    pad = " " * n
    return "\n".join(pad + line if line.strip() else line for line in text.strip("\n").split("\n"))


def sphere(bsdf):
    return SPHERE.format(bsdf=indent(bsdf, 8))


DIFFUSE_RGB = """<bsdf type="diffuse">
    <rgb name="reflectance" value="0.2, 0.5, 0.8"/>
</bsdf>"""

# name -> (what it tests, object XML)
CASES = {
    "diffuse": (
        "diffuse (Lambert) with an rgb reflectance 0.2,0.5,0.8.",
        sphere(DIFFUSE_RGB)),
    "conductor_au": (
        "smooth conductor by material name Au (Mitsuba's RGB eta/k from its spectral data, "
        "see facts.json conductors.Au); specular_reflectance default 1.",
        sphere("""<bsdf type="conductor">
    <string name="material" value="Au"/>
</bsdf>""")),
    "roughconductor_ggx_cu": (
        "rough conductor, GGX, isotropic alpha 0.3, material Cu; sample_visible default true.",
        sphere("""<bsdf type="roughconductor">
    <string name="distribution" value="ggx"/>
    <float name="alpha" value="0.3"/>
    <string name="material" value="Cu"/>
</bsdf>""")),
    "roughconductor_beckmann_aniso": (
        "rough conductor, Beckmann, anisotropic alpha_u 0.05 alpha_v 0.4 (u, v = the sphere's "
        "dp/du, dp/dv tangent frame), eta and k given as rgb.",
        sphere("""<bsdf type="roughconductor">
    <string name="distribution" value="beckmann"/>
    <float name="alpha_u" value="0.05"/>
    <float name="alpha_v" value="0.4"/>
    <rgb name="eta" value="0.2, 0.9, 1.1"/>
    <rgb name="k" value="3.9, 2.4, 2.2"/>
</bsdf>""")),
    "plastic": (
        "smooth plastic (specular dielectric coat over diffuse 0.3,0.1,0.05 with internal "
        "scattering), int_ior/ext_ior left at Mitsuba's defaults (polypropylene 1.49 / air "
        "1.000277), nonlinear default false.",
        sphere("""<bsdf type="plastic">
    <rgb name="diffuse_reflectance" value="0.3, 0.1, 0.05"/>
</bsdf>""")),
    "roughplastic_ggx_nonlinear": (
        "rough plastic, GGX alpha 0.2, nonlinear true (the diffuse colour shifts with internal "
        "scattering), diffuse 0.1,0.3,0.5, int_ior 1.5 ext_ior 1.0.",
        sphere("""<bsdf type="roughplastic">
    <string name="distribution" value="ggx"/>
    <float name="alpha" value="0.2"/>
    <boolean name="nonlinear" value="true"/>
    <rgb name="diffuse_reflectance" value="0.1, 0.3, 0.5"/>
    <float name="int_ior" value="1.5"/>
    <float name="ext_ior" value="1.0"/>
</bsdf>""")),
    "roughplastic_beckmann_linear": (
        "rough plastic, Beckmann alpha 0.4, nonlinear false, diffuse 0.5,0.3,0.1, int_ior given "
        "by name (\"bk7\" = 1.5046), ext_ior 1.0.",
        sphere("""<bsdf type="roughplastic">
    <string name="distribution" value="beckmann"/>
    <float name="alpha" value="0.4"/>
    <boolean name="nonlinear" value="false"/>
    <rgb name="diffuse_reflectance" value="0.5, 0.3, 0.1"/>
    <string name="int_ior" value="bk7"/>
    <float name="ext_ior" value="1.0"/>
</bsdf>""")),
    "dielectric": (
        "smooth dielectric glass sphere, int_ior 1.5, ext_ior exactly 1.0 (Mitsuba's default "
        "ext_ior is air, 1.000277); caustic on the floor through max_depth 6.",
        sphere("""<bsdf type="dielectric">
    <float name="int_ior" value="1.5"/>
    <float name="ext_ior" value="1.0"/>
</bsdf>""")),
    "roughdielectric_ggx": (
        "rough dielectric, GGX alpha 0.2, int_ior 1.5, ext_ior 1.0 (reflection and "
        "transmission through microfacets).",
        sphere("""<bsdf type="roughdielectric">
    <string name="distribution" value="ggx"/>
    <float name="alpha" value="0.2"/>
    <float name="int_ior" value="1.5"/>
    <float name="ext_ior" value="1.0"/>
</bsdf>""")),
    "thindielectric": (
        "thin dielectric (a pane: reflection with multiple inter-reflection, straight "
        "transmission) on the sphere, int_ior 1.5, ext_ior 1.0.",
        sphere("""<bsdf type="thindielectric">
    <float name="int_ior" value="1.5"/>
    <float name="ext_ior" value="1.0"/>
</bsdf>""")),
    "twosided_roughplastic": (
        "twosided wrapping roughplastic (GGX alpha 0.3, diffuse 0.2,0.4,0.6) on an open "
        "rectangle whose front (+z) normal points away from both the camera and the light, so "
        "the image shows its back side: black without twosided (Mitsuba's BSDFs are "
        "one-sided).",
        """    <!-- a 2x2 rectangle centred at (0,1.1,0); lookat turns its front normal to
         (-0.4,-0.3,-1), away from the camera and the light -->
    <shape type="rectangle" id="object">
        <transform name="to_world">
            <scale value="0.95"/>
            <lookat origin="0, 1.1, 0" target="-0.4, 0.8, -1" up="0, 1, 0"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="roughplastic">
                <string name="distribution" value="ggx"/>
                <float name="alpha" value="0.3"/>
                <rgb name="diffuse_reflectance" value="0.2, 0.4, 0.6"/>
                <float name="int_ior" value="1.5"/>
                <float name="ext_ior" value="1.0"/>
            </bsdf>
        </bsdf>
    </shape>
"""),
    "blendbsdf": (
        "blendbsdf weight 0.3: 0.7 x the first nested BSDF (diffuse 0.2,0.5,0.8) + 0.3 x the "
        "second (roughconductor GGX alpha 0.2, Au).",
        sphere("""<bsdf type="blendbsdf">
    <float name="weight" value="0.3"/>
    <bsdf type="diffuse">
        <rgb name="reflectance" value="0.2, 0.5, 0.8"/>
    </bsdf>
    <bsdf type="roughconductor">
        <string name="distribution" value="ggx"/>
        <float name="alpha" value="0.2"/>
        <string name="material" value="Au"/>
    </bsdf>
</bsdf>""")),
    "spectrum": (
        "spectrum to RGB: the sphere's diffuse reflectance and the light's radiance are "
        "<spectrum> wavelength:value lists (RGB mode integrates them against CIE 1931: "
        "reflectances bounded and with the D65 factor, emitters unbounded and without it), "
        "the floor's 0.5 is a uniform <spectrum> (stays 0.5). The RGB values Mitsuba makes of "
        "them are in facts.json (spectrum_scene).",
        sphere("""<bsdf type="diffuse">
    <spectrum name="reflectance" value="400:0.1, 450:0.2, 500:0.6, 550:0.8, 600:0.5, 650:0.3, 700:0.2"/>
</bsdf>""")),
    "disk": (
        "the disk shape (unit radius in z=0, normal +z, one-sided) tilted toward the camera "
        "and the light, diffuse 0.2,0.5,0.8.",
        """    <!-- unit disk centred at (0,1,0); lookat turns its normal to (0.4,0.3,1) -->
    <shape type="disk" id="object">
        <transform name="to_world">
            <lookat origin="0, 1, 0" target="0.4, 1.3, 1" up="0, 1, 0"/>
        </transform>
""" + indent(DIFFUSE_RGB, 8) + """
    </shape>
"""),
    "cylinder": (
        "the cylinder shape given by p0, p1, radius (open: no caps; normals point outward, so "
        "its inside, seen through the open end, is a back face and black with a one-sided "
        "diffuse), diffuse 0.2,0.5,0.8.",
        """    <!-- axis from (-1.2,0.6,-0.4) to (0.9,0.6,0.8), radius 0.6: lying on the floor,
         the camera looks into its open right end -->
    <shape type="cylinder" id="object">
        <point name="p0" x="-1.2" y="0.6" z="-0.4"/>
        <point name="p1" x="0.9" y="0.6" z="0.8"/>
        <float name="radius" value="0.6"/>
""" + indent(DIFFUSE_RGB, 8) + """
    </shape>
"""),
    "cube": (
        "the cube shape ([-1,1]^3) with a to_world of scale, rotate, translate applied in the "
        "order written (each one left-multiplies), diffuse 0.2,0.5,0.8.",
        """    <!-- a 1.4-wide cube turned 30 deg about y, resting on the floor -->
    <shape type="cube" id="object">
        <transform name="to_world">
            <scale value="0.7"/>
            <rotate y="1" angle="30"/>
            <translate x="0" y="0.7" z="0"/>
        </transform>
""" + indent(DIFFUSE_RGB, 8) + """
    </shape>
"""),
}

# Texture cases (issue 13, item 3: `checkerboard`): name -> (what, object XML, floor
# reflectance XML replacing the grey one). They exercise each shape's (u, v) as Mitsuba defines
# it, `to_uv`, a top-level texture used by <ref>, and textured colours of several BSDFs.
FLOOR_CHECKER = """<texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.8, 0.8, 0.8"/>
                <rgb name="color1" value="0.1, 0.1, 0.1"/>
                <transform name="to_uv">
                    <scale x="6" y="6"/>
                </transform>
            </texture>"""


def checker(name, c0, c1, sx, sy, extra=""):
    return f"""<texture type="checkerboard" name="{name}">
    <rgb name="color0" value="{c0}"/>
    <rgb name="color1" value="{c1}"/>
    <transform name="to_uv">
        <scale x="{sx}" y="{sy}"/>{extra}
    </transform>
</texture>"""


# A square pyramid (base 2x2 on the floor, apex at height 1.5) whose four sides each map onto
# the whole unit square, so positions carry different (u, v) on different faces (seams); the
# base is left out. Written beside the scenes by main().
PYRAMID_OBJ = """# luch issue 13: a pyramid with per-face texture coordinates (benches/peers/mitsuba_bsdf_scenes.py)
v -1 0 -1
v 1 0 -1
v 1 0 1
v -1 0 1
v 0 1.5 0
vt 0 0
vt 1 0
vt 0.5 1
f 4/1 3/2 5/3
f 3/1 2/2 5/3
f 2/1 1/2 5/3
f 1/1 4/2 5/3
"""

TEXTURE_CASES = {
    "checker_sphere": (
        "checkerboard textures: the floor rectangle's (u, v) = ((x+1)/2, (y+1)/2) with to_uv "
        "scale 6, and a sphere's (phi/2pi, theta/pi) about its local z with to_uv scale 8x4 "
        "and a sphere to_world rotation (its local z tilted), diffuse.",
        """    <shape type="sphere" id="object">
        <transform name="to_world">
            <rotate x="1" angle="60"/>
            <rotate y="1" angle="20"/>
            <translate x="0" y="1" z="0"/>
        </transform>
""" + indent("""<bsdf type="diffuse">
""" + indent(checker("reflectance", "0.9, 0.35, 0.1", "0.1, 0.3, 0.9", 8, 4), 4) + """
</bsdf>""", 8) + """
    </shape>
""",
        FLOOR_CHECKER),
    "checker_shapes": (
        "checkerboard (u, v) of the cube (Mitsuba's per-face layout), the open cylinder "
        "(phi/2pi, z) and the disk (r, phi/2pi); one top-level texture shared by <ref> "
        "(with a to_uv offset), diffuse.",
        """    <texture type="checkerboard" id="checks">
        <rgb name="color0" value="0.85, 0.8, 0.2"/>
        <rgb name="color1" value="0.1, 0.2, 0.6"/>
        <transform name="to_uv">
            <scale x="4" y="4"/>
            <translate x="0.25" y="0.1"/>
        </transform>
    </texture>
    <shape type="cube" id="object">
        <transform name="to_world">
            <scale value="0.6"/>
            <rotate y="1" angle="35"/>
            <translate x="-1.4" y="0.6" z="0"/>
        </transform>
        <bsdf type="diffuse">
            <ref name="reflectance" id="checks"/>
        </bsdf>
    </shape>
    <shape type="cylinder" id="cylinder">
        <point name="p0" x="0.4" y="0.45" z="-0.8"/>
        <point name="p1" x="1.7" y="0.45" z="0.3"/>
        <float name="radius" value="0.45"/>
        <bsdf type="diffuse">
            <ref name="reflectance" id="checks"/>
        </bsdf>
    </shape>
    <shape type="disk" id="disk">
        <transform name="to_world">
            <scale value="0.6"/>
            <lookat origin="0, 1.4, 0.8" target="0.3, 1.6, 2" up="0, 1, 0"/>
        </transform>
        <bsdf type="diffuse">
            <ref name="reflectance" id="checks"/>
        </bsdf>
    </shape>
""",
        FLOOR_RGB),
    "checker_obj_plastic": (
        "an OBJ with vt (per-face texture coordinates, seams; Mitsuba's default "
        "flip_tex_coords v -> 1 - v) under a roughplastic whose diffuse_reflectance is a "
        "checkerboard (the specular sampling weight uses the texture's mean).",
        """    <shape type="obj" id="object">
        <string name="filename" value="meshes/pyramid_uv.obj"/>
        <boolean name="face_normals" value="true"/>
""" + indent("""<bsdf type="roughplastic">
    <float name="alpha" value="0.2"/>
""" + indent(checker("diffuse_reflectance", "0.8, 0.2, 0.1", "0.1, 0.6, 0.2", 4, 4), 4) + """
</bsdf>""", 8) + """
    </shape>
""",
        FLOOR_RGB),
    "checker_conductor": (
        "a roughconductor (Cu, GGX alpha 0.15) whose specular_reflectance is a checkerboard "
        "(1 against 0.25), on the default sphere.",
        sphere("""<bsdf type="roughconductor">
    <string name="material" value="Cu"/>
    <float name="alpha" value="0.15"/>
""" + indent(checker("specular_reflectance", "1, 1, 1", "0.25, 0.25, 0.25", 8, 4), 4) + """
</bsdf>"""),
        FLOOR_RGB),
}

# Image textures (issue 14, item 2: `bitmap`), written beside the scenes by main() into
# textures/ with the standard library only (PNG: zlib; Radiance HDR: flat RGBE scanlines).
def png_bytes(width, height, channels, rows):
    """An 8-bit PNG (colour type 0 grey, 4 grey + alpha, 2 RGB, 6 RGBA); rows[y] = flat list
    of bytes."""
    kind = {1: 0, 2: 4, 3: 2, 4: 6}[channels]
    raw = b"".join(b"\x00" + bytes(r) for r in rows)

    def chunk(tag, data):
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))
    return (b"\x89PNG\r\n\x1a\n"
            + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, kind, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def hdr_bytes(width, height, rgbe_rows):
    """A Radiance RGBE file with flat (uncompressed) scanlines, row 0 = top (-Y)."""
    head = f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {height} +X {width}\n".encode()
    return head + b"".join(bytes(v for px in r for v in px) for r in rgbe_rows)


def texels_16x8():
    """16x8 RGB bytes, every texel distinct (a fixed scramble of the texel index)."""
    rows = []
    for y in range(8):
        row = []
        for x in range(16):
            i = y * 16 + x
            row += [40 + (i * 37) % 200, 30 + (i * 91 + 17) % 210, 50 + (i * 53 + 101) % 190]
        rows.append(row)
    return rows


# 4x2 RGBE texels: Mitsuba 3 and the image crate both decode (m, e) as m·2^(e-136), so
# exponent 128 gives m/256 and 129 twice that (texels above 1).
HDR_TEXELS = [
    [(200, 40, 20, 128), (30, 180, 60, 128), (20, 50, 220, 128), (160, 160, 160, 129)],
    [(250, 200, 10, 128), (10, 120, 240, 129), (128, 64, 32, 128), (90, 220, 200, 128)],
]

TEXTURE_FILES = {
    "textures/texels16x8.png": lambda: png_bytes(16, 8, 3, texels_16x8()),
    "textures/float4x2.hdr": lambda: hdr_bytes(4, 2, HDR_TEXELS),
    # Grey roughness values, read raw: alpha 30/255 .. 150/255.
    "textures/alpha4x2.png": lambda: png_bytes(4, 2, 1, [[30, 150, 60, 110], [90, 130, 45, 75]]),
    # Grey with alpha (alpha ignored for colours), read raw: 3x3 bytes.
    "textures/grey_alpha3x3.png": lambda: png_bytes(3, 3, 2, [
        [v for g, a in r for v in (g, a)] for r in [
            [(255, 0), (60, 255), (200, 128)],
            [(20, 255), (140, 10), (90, 255)],
            [(230, 40), (5, 255), (170, 200)]]]),
}


def bitmap(name, file, extra="", to_uv=""):
    uv = f"""
    <transform name="to_uv">
        {to_uv}
    </transform>""" if to_uv else ""
    return f"""<texture type="bitmap" name="{name}">
    <string name="filename" value="{file}"/>{extra}{uv}
</texture>"""


TEXTURE_CASES.update({
    "bitmap_floor": (
        "bitmap textures of a 16x8 sRGB PNG with distinct texels: on the floor `nearest` with "
        "wrap_mode mirror and to_uv scale 2x3 then translate (-0.3, 0.1), on the sphere (the "
        "same file: one image) bilinear (default) with repeat (default) and to_uv scale 3x2.",
        sphere("""<bsdf type="diffuse">
""" + indent(bitmap("reflectance", "textures/texels16x8.png", to_uv='<scale x="3" y="2"/>'),
             4) + """
</bsdf>"""),
        bitmap("reflectance", "textures/texels16x8.png",
               '\n    <string name="filter_type" value="nearest"/>'
               '\n    <string name="wrap_mode" value="mirror"/>',
               '<scale x="2" y="3"/>\n        <translate x="-0.3" y="0.1"/>').replace(
                   "\n", "\n            ")),
    "bitmap_float": (
        "a 4x2 float Radiance HDR (linear, texels up to 1.9) as a roughplastic sphere's "
        "diffuse_reflectance, bilinear repeat with to_uv scale 2; the floor the 16x8 PNG "
        "bilinear with wrap_mode clamp and to_uv scale 1.6 then translate (-0.3, -0.3) (the "
        "clamped border texels stretch over the floor's edges); a grey-and-alpha PNG read raw "
        "(no sRGB decode, alpha ignored) nowhere but the error tests use it too.",
        sphere("""<bsdf type="roughplastic">
    <float name="alpha" value="0.25"/>
""" + indent(bitmap("diffuse_reflectance", "textures/float4x2.hdr",
                    to_uv='<scale x="2" y="2"/>'), 4) + """
</bsdf>"""),
        bitmap("reflectance", "textures/texels16x8.png",
               '\n    <string name="wrap_mode" value="clamp"/>',
               '<scale value="1.6"/>\n        <translate x="-0.3" y="-0.3"/>').replace(
                   "\n", "\n            ")),
    "bitmap_raw_conductor": (
        "a 3x3 grey-and-alpha 8-bit PNG read with raw true (bytes/255, no sRGB decode; alpha "
        "ignored) as a roughconductor's specular_reflectance (Al, GGX alpha 0.2), nearest with "
        "to_uv scale 6x3 on the sphere; floor plain grey.",
        sphere("""<bsdf type="roughconductor">
    <string name="material" value="Al"/>
    <float name="alpha" value="0.2"/>
""" + indent(bitmap("specular_reflectance", "textures/grey_alpha3x3.png",
                    '\n    <boolean name="raw" value="true"/>'
                    '\n    <string name="filter_type" value="nearest"/>',
                    to_uv='<scale x="6" y="3"/>'), 4) + """
</bsdf>"""),
        FLOOR_RGB),
    "bitmap_alpha_conductor": (
        "a roughconductor (Cu, GGX) whose alpha is a bitmap: a 4x2 grey 8-bit PNG read raw "
        "(alpha = byte/255, 0.12 to 0.59), bilinear, to_uv scale 4x2, on the sphere (Mitsuba "
        "evaluates a float texture with eval_1: the texel's value); floor plain grey.",
        sphere("""<bsdf type="roughconductor">
    <string name="material" value="Cu"/>
    <string name="distribution" value="ggx"/>
""" + indent(bitmap("alpha", "textures/alpha4x2.png",
                    '\n    <boolean name="raw" value="true"/>',
                    to_uv='<scale x="4" y="2"/>'), 4) + """
</bsdf>"""),
        FLOOR_RGB),
})

# Bump and normal maps (issue 14, item 4): a grey height field and an RGB tangent-space normal
# map, both read raw.
def height_8x8():
    """8x8 grey bytes: a smooth bump pattern (two sines) plus a fixed scramble, 20..235."""
    rows = []
    for y in range(8):
        row = []
        for x in range(8):
            h = 0.5 + 0.3 * math.sin(2 * math.pi * x / 8) * math.cos(2 * math.pi * y / 8)
            h += 0.15 * (((x * 5 + y * 3) * 7) % 11 - 5) / 5
            row.append(int(round(20 + 215 * min(max(h, 0.0), 1.0))))
        rows.append(row)
    return rows


def normal_4x4():
    """4x4 RGB bytes: unit normals tilted up to ~40 deg in varied directions, (n + 1)/2·255."""
    rows = []
    for y in range(4):
        row = []
        for x in range(4):
            a = 2 * math.pi * ((x * 3 + y * 5) % 8) / 8
            t = math.radians(10 + 10 * ((x + 2 * y) % 4))
            n = (math.sin(t) * math.cos(a), math.sin(t) * math.sin(a), math.cos(t))
            row += [int(round((c + 1) / 2 * 255)) for c in n]
        rows.append(row)
    return rows


TEXTURE_FILES["textures/height8x8.png"] = lambda: png_bytes(8, 8, 1, height_8x8())
TEXTURE_FILES["textures/normal4x4.png"] = lambda: png_bytes(4, 4, 3, normal_4x4())

RAW = '\n    <boolean name="raw" value="true"/>'

TEXTURE_CASES.update({
    "bumpmap_sphere": (
        "bumpmap (scale 0.15) of an 8x8 grey height field read raw, bilinear, to_uv scale 4x2, "
        "around a diffuse on the sphere: the sphere's dp/du, dp/dv, the bilinear gradient, "
        "Mitsuba 3.9's flip of the perturbed normal and its shadowing term.",
        sphere("""<bsdf type="bumpmap">
    <float name="scale" value="0.15"/>
""" + indent(bitmap("height", "textures/height8x8.png", RAW, to_uv='<scale x="4" y="2"/>'), 4)
            + """
""" + indent(DIFFUSE_RGB, 4) + """
</bsdf>"""),
        FLOOR_RGB),
    "bumpmap_pyramid": (
        "bumpmap (scale 0.3) of the 8x8 height field on the OBJ pyramid (per-face vt): "
        "the triangles' dp/du, dp/dv from their corners' (u, v), around a roughplastic.",
        """    <shape type="obj" id="object">
        <string name="filename" value="meshes/pyramid_uv.obj"/>
        <boolean name="face_normals" value="true"/>
""" + indent("""<bsdf type="bumpmap">
    <float name="scale" value="0.3"/>
""" + indent(bitmap("height", "textures/height8x8.png", RAW), 4) + """
    <bsdf type="roughplastic">
        <float name="alpha" value="0.3"/>
        <rgb name="diffuse_reflectance" value="0.7, 0.4, 0.2"/>
    </bsdf>
</bsdf>""", 8) + """
    </shape>
""",
        FLOOR_RGB),
    "normalmap_sphere": (
        "normalmap of a 4x4 RGB tangent-space normal map read raw (bilinear, to_uv scale 6x3) "
        "around a diffuse on the sphere: the tangent frame from dp/du.",
        sphere("""<bsdf type="normalmap">
""" + indent(bitmap("normalmap", "textures/normal4x4.png", RAW, to_uv='<scale x="6" y="3"/>'), 4)
            + """
""" + indent(DIFFUSE_RGB, 4) + """
</bsdf>"""),
        FLOOR_RGB),
})

# Alpha masks (issue 14, item 5): Mitsuba's `mask` around a diffuse on a rectangle standing
# before the sphere's place, a binary 8x8 mask read raw and filtered bilinearly (opacities
# between 0 and 1 at the texel edges, so the stochastic test matters there too), and a constant
# opacity.
def mask_8x8():
    """8x8 grey bytes, 0 or 255: a fixed pattern of leaves and holes (37 opaque texels)."""
    return [[255 if ((x * 3 + y * 5) % 7) < 4 or (x == y) else 0 for x in range(8)]
            for y in range(8)]


TEXTURE_FILES["textures/mask8x8.png"] = lambda: png_bytes(8, 8, 1, mask_8x8())


def mask_rectangle(opacity_xml):
    return """    <!-- a 2x2 rectangle standing at z = 0.3, centred at y = 1.05, facing the camera
         (+z); its mask lets the floor and the light's shadow show through -->
    <shape type="rectangle" id="object">
        <transform name="to_world">
            <scale value="1.0"/>
            <translate x="0" y="1.05" z="0.3"/>
        </transform>
        <bsdf type="mask">
""" + indent(opacity_xml, 12) + """
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.2, 0.6, 0.3"/>
            </bsdf>
        </bsdf>
    </shape>
"""


TEXTURE_CASES.update({
    "mask_bitmap": (
        "mask (opacity: a binary 8x8 bitmap read raw, bilinear, to_uv scale 2x2) around a "
        "diffuse on a rectangle: camera, bounce and shadow rays pass where it is transparent; "
        "luch's stochastic any-hit test against Mitsuba's null BSDF lobe.",
        mask_rectangle(bitmap("opacity", "textures/mask8x8.png", RAW,
                              to_uv='<scale x="2" y="2"/>')),
        FLOOR_RGB),
    "mask_constant": (
        "mask of constant opacity 0.4 around a diffuse on a rectangle.",
        mask_rectangle('<float name="opacity" value="0.4"/>'),
        FLOOR_RGB),
})

# Emitter cases (issue 13, item 4): the diffuse sphere under another light. name -> (what,
# object XML, light XML replacing the area light, extra integrator XML).
ENVMAP_FILE = "envmaps/sky.hdr"
ENVMAP_W, ENVMAP_H = 32, 16


def envmap_texels():
    """The test sky, 32 x 16 lat-long (row 0 = straight up, Mitsuba's convention): a blue
    sky brightening towards the horizon, a dim brown ground below it, a warm 2 x 2 "sun" at
    theta ~ 37 deg (rows 3-4) and u ~ 0.30 (columns 9-10), and a green patch low in the sky
    opposite it, so a rotated or mirrored map shows as a wrong shadow and a wrong tint."""
    rows = []
    for j in range(ENVMAP_H):
        theta = math.pi * j / (ENVMAP_H - 1)
        row = []
        for i in range(ENVMAP_W):
            if theta < math.pi / 2:
                k = theta / (math.pi / 2)
                c = (0.25 + 0.55 * k, 0.45 + 0.4 * k, 0.9 + 0.1 * k)
            else:
                c = (0.12, 0.09, 0.06)
            if j in (3, 4) and i in (9, 10):
                c = (120.0, 100.0, 70.0)
            if j in (6, 7) and 24 <= i <= 27:
                c = (0.2, 1.5, 0.3)
            row.append(c)
        rows.append(row)
    return rows


def rgbe(c):
    """Radiance RGBE of an RGB triple (Ward's encoding: shared exponent of the largest)."""
    m = max(c)
    if m < 1e-32:
        return bytes([0, 0, 0, 0])
    f, e = math.frexp(m)  # m = f * 2^e, f in [0.5, 1)
    scale = 256.0 / 2.0 ** e
    return bytes([int(x * scale) for x in c] + [e + 128])


def write_hdr(path, rows):
    """A flat (uncompressed) Radiance .hdr file, rows top to bottom."""
    h, w = len(rows), len(rows[0])
    with open(path, "wb") as f:
        f.write(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n")
        f.write(f"-Y {h} +X {w}\n".encode())
        for row in rows:
            for c in row:
                f.write(rgbe(c))


ENVMAP = """    <!-- environment: the lat-long sky of envmaps/sky.hdr, scaled, turned about +y -->
    <emitter type="envmap" id="light">
        <string name="filename" value="{file}"/>
        <float name="scale" value="1.5"/>
        <transform name="to_world">
            <rotate y="1" angle="60"/>
        </transform>
    </emitter>

""".format(file=ENVMAP_FILE)

EMITTER_CASES = {
    "envmap": (
        "envmap emitter instead of the area light: a 32x16 Radiance .hdr sky (written by this "
        "script: blue sky, brown ground, a bright 2x2 sun, a green patch) with scale 1.5 and "
        "to_world rotated 60 deg about +y; the diffuse sphere. Tests the lat-long mapping, "
        "bilinear lookup, scale, to_world and the importance-sampled light with MIS.",
        sphere(DIFFUSE_RGB),
        ENVMAP,
        ""),
    "envmap_rough": (
        "the envmap scene with a rough conductor sphere (GGX alpha 0.2, Au): the sun's "
        "highlight is found by both BSDF and light sampling (MIS on both).",
        sphere("""<bsdf type="roughconductor">
    <string name="distribution" value="ggx"/>
    <float name="alpha" value="0.2"/>
    <string name="material" value="Au"/>
</bsdf>"""),
        ENVMAP,
        ""),
    "spot": (
        "spot emitter instead of the area light: intensity 80 at (2,4,3) aimed at (0,0.5,0), "
        "cutoff_angle 30, beam_width left at its default (cutoff x 3/4 = 22.5), so the smooth "
        "falloff between 22.5 and 30 degrees crosses the floor and the sphere.",
        sphere(DIFFUSE_RGB),
        """    <!-- spot: at the origin of its frame, shining along +z; lookat aims +z -->
    <emitter type="spot" id="light">
        <transform name="to_world">
            <lookat origin="2, 4, 3" target="0, 0.5, 0" up="0, 1, 0"/>
        </transform>
        <rgb name="intensity" value="80, 80, 80"/>
        <float name="cutoff_angle" value="30"/>
    </emitter>

""",
        ""),
    "directional": (
        "directional emitter instead of the area light: irradiance 3 travelling along "
        "direction (-0.5,-1,-0.4) (a delta light at infinity: the sphere's shadow falls left "
        "and back).",
        sphere(DIFFUSE_RGB),
        """    <!-- directional: light travels along `direction` -->
    <emitter type="directional" id="light">
        <vector name="direction" x="-0.5" y="-1" z="-0.4"/>
        <rgb name="irradiance" value="3, 3, 3"/>
    </emitter>

""",
        ""),
    "hide_emitters": (
        "path integrator hide_emitters true: the diffuse sphere lit by a 1x1 area light in "
        "view instead of the shared one (low, right of and in front of the sphere at "
        "(1.2,0.6,-0.5), facing it and partly the camera, the floor behind it as the camera "
        "sees it) and, unlike the shared layout, a constant environment of 0.2. Mitsuba 3.9.1 "
        "passes camera rays through every area emitter (the floor behind the light shows, lit "
        "by the environment only) and hides the environment from camera rays; both still "
        "light the scene.",
        sphere(DIFFUSE_RGB),
        """    <!-- light: a 1x1 rectangle in view, emitting from +z toward the sphere -->
    <shape type="rectangle" id="light">
        <transform name="to_world">
            <scale value="0.5"/>
            <lookat origin="1.2, 0.6, -0.5" target="0, 1, 0" up="0, 1, 0"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0, 0, 0"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="30, 30, 30"/>
        </emitter>
    </shape>

    <emitter type="constant" id="environment">
        <rgb name="radiance" value="0.2, 0.2, 0.2"/>
    </emitter>

""",
        '        <boolean name="hide_emitters" value="true"/>\n'),
}

# The spectrum case gives the floor and the light as spectra too.
SPECTRUM_FLOOR = '<spectrum name="reflectance" value="0.5"/>'
SPECTRUM_RADIANCE = '<spectrum name="radiance" value="400:20, 500:30, 600:35, 700:40"/>'


def scene_xml(name):
    spectral = name == "spectrum"
    floor = SPECTRUM_FLOOR if spectral else FLOOR_RGB
    if name in EMITTER_CASES:
        what, obj, light, integrator_extra = EMITTER_CASES[name]
    elif name in TEXTURE_CASES:
        what, obj, floor = TEXTURE_CASES[name]
        light = AREA_LIGHT.format(radiance=RADIANCE_RGB)
        integrator_extra = ""
    else:
        what, obj = CASES[name]
        light = AREA_LIGHT.format(radiance=SPECTRUM_RADIANCE if spectral else RADIANCE_RGB)
        integrator_extra = ""
    head = HEADER.format(
        name=name,
        what=textwrap.fill(what, 100, initial_indent="     Tests: ", subsequent_indent="       "),
        floor_reflectance=floor,
        light=light,
        integrator_extra=integrator_extra)
    return head + "    <!-- the object -->\n" + obj + "</scene>\n"


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out-dir", default=OUT_DIR, help=f"where to write (default {OUT_DIR})")
    args = p.parse_args()
    os.makedirs(args.out_dir, exist_ok=True)
    os.makedirs(os.path.join(args.out_dir, "meshes"), exist_ok=True)
    with open(os.path.join(args.out_dir, "meshes", "pyramid_uv.obj"), "w") as f:
        f.write(PYRAMID_OBJ)
    os.makedirs(os.path.join(args.out_dir, "textures"), exist_ok=True)
    for rel, make in TEXTURE_FILES.items():
        with open(os.path.join(args.out_dir, rel), "wb") as f:
            f.write(make())
    os.makedirs(os.path.join(args.out_dir, "envmaps"), exist_ok=True)
    write_hdr(os.path.join(args.out_dir, ENVMAP_FILE), envmap_texels())
    for name in [*CASES, *EMITTER_CASES, *TEXTURE_CASES]:
        path = os.path.join(args.out_dir, name + ".xml")
        with open(path, "w") as f:
            f.write(scene_xml(name))
        print(path)


if __name__ == "__main__":
    main()
