<?xml version="1.0" encoding="utf-8"?>
<!-- luch issue 13, one-object BSDF scene "mask_bitmap" (written by benches/peers/mitsuba_bsdf_scenes.py;
     reference: ref/mask_bitmap.exr by benches/peers/mitsuba_bsdf_refs.py).
     Tests: mask (opacity: a binary 8x8 bitmap read raw, bilinear, to_uv scale 2x2) around a diffuse
       on a rectangle: camera, bounce and shadow rays pass where it is transparent; luch's
       stochastic any-hit test against Mitsuba's null BSDF lobe.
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
    <!-- a 2x2 rectangle standing at z = 0.3, centred at y = 1.05, facing the camera
         (+z); its mask lets the floor and the light's shadow show through -->
    <shape type="rectangle" id="object">
        <transform name="to_world">
            <scale value="1.0"/>
            <translate x="0" y="1.05" z="0.3"/>
        </transform>
        <bsdf type="mask">
            <texture type="bitmap" name="opacity">
                <string name="filename" value="textures/mask8x8.png"/>
                <boolean name="raw" value="true"/>
                <transform name="to_uv">
                    <scale x="2" y="2"/>
                </transform>
            </texture>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.2, 0.6, 0.3"/>
            </bsdf>
        </bsdf>
    </shape>
</scene>
