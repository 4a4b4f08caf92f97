<?xml version="1.0" encoding="utf-8"?>
<!-- luch issue 13, one-object BSDF scene "hide_emitters" (written by benches/peers/mitsuba_bsdf_scenes.py;
     reference: ref/hide_emitters.exr by benches/peers/mitsuba_bsdf_refs.py).
     Tests: path integrator hide_emitters true: the diffuse sphere lit by a 1x1 area light in view
       instead of the shared one (low, right of and in front of the sphere at (1.2,0.6,-0.5), facing
       it and partly the camera, the floor behind it as the camera sees it) and, unlike the shared
       layout, a constant environment of 0.2. Mitsuba 3.9.1 passes camera rays through every area
       emitter (the floor behind the light shows, lit by the environment only) and hides the
       environment from camera rays; both still light the scene.
     Shared layout: camera at (0,2.2,6.5) looking at (0,0.8,0), fov 40 (x), 64x48 box filter;
     path integrator max_depth 6; 8x8 grey (0.5) diffuse floor at y=0; one 1.5x1.5 area light
     at (3,5,2) facing (0,1,0); no environment light. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="6"/>
        <boolean name="hide_emitters" value="true"/>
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

    <!-- light: a 1x1 rectangle in view, emitting from +z toward the sphere -->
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

    <!-- the object -->
    <shape type="sphere" id="object">
        <point name="center" x="0" y="1" z="0"/>
        <float name="radius" value="1"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.2, 0.5, 0.8"/>
        </bsdf>
    </shape>
</scene>
