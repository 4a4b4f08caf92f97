<?xml version="1.0" encoding="utf-8"?>
<!-- Issue 14's textured scene for Mitsuba 3 (written by benches/peers/mitsuba_textured.py):
     the OBJ files of textured.toml with the MTL materials as Mitsuba plugins (Mitsuba reads
     OBJ geometry, not MTL). Reference: tests/data/textured/ref.exr. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>

    <sensor type="perspective" id="camera">
        <float name="fov" value="38"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world">
            <lookat origin="0, 2, 6" target="0, 0.7, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="128"/>
            <integer name="height" value="96"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <emitter type="envmap" id="sky">
        <string name="filename" value="sky.hdr"/>
    </emitter>

    <!-- floor: map_Kd -s 2 2 (sRGB, bilinear, repeat) -->
    <shape type="obj" id="floor">
        <string name="filename" value="floor.obj"/>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/tiles.png"/>
                <transform name="to_uv">
                    <scale x="2" y="2"/>
                </transform>
            </texture>
        </bsdf>
    </shape>

    <!-- bumpy: bump -bm 0.1 (raw heights) around the diffuse Kd -->
    <shape type="obj" id="bumpy">
        <string name="filename" value="bumpy.obj"/>
        <bsdf type="bumpmap">
            <float name="scale" value="0.1"/>
            <texture type="bitmap" name="height">
                <string name="filename" value="textures/height.png"/>
                <boolean name="raw" value="true"/>
            </texture>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.75, 0.35, 0.2"/>
            </bsdf>
        </bsdf>
    </shape>

    <!-- metal: illum 3, Kd 0, Ks, Ns 400, map_Ns: Beckmann, eta 0 k 1 (`none`), alpha baked
         per texel from rough.png as luch bakes it (rough_alpha.pfm, float32) -->
    <shape type="obj" id="metal">
        <string name="filename" value="metal.obj"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="beckmann"/>
            <string name="material" value="none"/>
            <rgb name="specular_reflectance" value="0.95, 0.75, 0.45"/>
            <texture type="bitmap" name="alpha">
                <string name="filename" value="textures/rough_alpha.pfm"/>
                <boolean name="raw" value="true"/>
            </texture>
        </bsdf>
    </shape>

    <!-- fence: map_d, a binary mask looked up `nearest` (opacity exactly 0 or 1) -->
    <shape type="obj" id="fence">
        <string name="filename" value="fence.obj"/>
        <bsdf type="mask">
            <texture type="bitmap" name="opacity">
                <string name="filename" value="textures/leaves.png"/>
                <boolean name="raw" value="true"/>
                <string name="filter_type" value="nearest"/>
            </texture>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.3, 0.55, 0.2"/>
            </bsdf>
        </bsdf>
    </shape>
</scene>
