<?xml version="1.0" encoding="utf-8"?>
<!-- luch issue 13, one-object BSDF scene "checker_shapes" (written by benches/peers/mitsuba_bsdf_scenes.py;
     reference: ref/checker_shapes.exr by benches/peers/mitsuba_bsdf_refs.py).
     Tests: checkerboard (u, v) of the cube (Mitsuba's per-face layout), the open cylinder (phi/2pi,
       z) and the disk (r, phi/2pi); one top-level texture shared by <ref> (with a to_uv offset),
       diffuse.
     Shared layout: camera at (0,2.2,6.5) looking at (0,0.8,0), fov 40 (x), 64x48 box filter;
     path integrator max_depth 6; 8x8 grey (0.5) diffuse floor at y=0; one 1.5x1.5 area light
     at (3,5,2) facing (0,1,0); no environment light. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>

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
            <rgb name="reflectance" value="0.5, 0.5, 0.5"/>
        </bsdf>
    </shape>

    <!-- light: emits from its +z side only; lookat turns +z toward the target -->
    <shape type="rectangle" id="light">
        <transform name="to_world">
            <scale value="0.75"/>
            <lookat origin="3, 5, 2" target="0, 1, 0" up="0, 1, 0"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0, 0, 0"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="30, 30, 30"/>
        </emitter>
    </shape>

    <!-- the object -->
    <texture type="checkerboard" id="checks">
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
</scene>
