<?xml version="1.0" encoding="utf-8"?>
<!-- luch issue 13, one-object BSDF scene "spot" (written by benches/peers/mitsuba_bsdf_scenes.py;
     reference: ref/spot.exr by benches/peers/mitsuba_bsdf_refs.py).
     Tests: spot emitter instead of the area light: intensity 80 at (2,4,3) aimed at (0,0.5,0),
       cutoff_angle 30, beam_width left at its default (cutoff x 3/4 = 22.5), so the smooth falloff
       between 22.5 and 30 degrees crosses the floor and the sphere.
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

    <!-- spot: at the origin of its frame, shining along +z; lookat aims +z -->
    <emitter type="spot" id="light">
        <transform name="to_world">
            <lookat origin="2, 4, 3" target="0, 0.5, 0" up="0, 1, 0"/>
        </transform>
        <rgb name="intensity" value="80, 80, 80"/>
        <float name="cutoff_angle" value="30"/>
    </emitter>

    <!-- the object -->
    <shape type="sphere" id="object">
        <point name="center" x="0" y="1" z="0"/>
        <float name="radius" value="1"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.2, 0.5, 0.8"/>
        </bsdf>
    </shape>
</scene>
