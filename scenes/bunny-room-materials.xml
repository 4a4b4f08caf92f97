<?xml version="1.0" encoding="utf-8"?>
<!-- bunny-room-materials: scenes/bunny-room.toml's 16 Stanford bunnies (1,111,230 triangles with the
     room) with six BSDF kinds (rough conductor, rough plastic, rough dielectric, diffuse, smooth
     plastic, smooth conductor): a >= 1M-triangle interior for measuring material-coherent shading
     (issue 15 item 2, docs/render-profile.md). Needs ../shared/data. Generated; see scenes/README.md. -->
<scene version="3.0.0">
	<integrator type="path"><integer name="max_depth" value="-1"/></integrator>
	<sensor type="perspective">
		<float name="fov" value="65"/>
		<string name="fov_axis" value="y"/>
		<transform name="to_world"><lookat origin="0, 2.6, 5.6" target="0, 1.0, -1.5" up="0, 1, 0"/></transform>
		<sampler type="independent"><integer name="sample_count" value="16"/></sampler>
		<film type="hdrfilm"><integer name="width" value="640"/><integer name="height" value="480"/><rfilter type="box"/></film>
	</sensor>
	<bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.7, 0.7, 0.7"/></bsdf>
	<bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.7, 0.15, 0.12"/></bsdf>
	<bsdf type="diffuse" id="black"><rgb name="reflectance" value="0, 0, 0"/></bsdf>
	<bsdf type="roughconductor" id="roughmetal"><float name="alpha" value="0.15"/><string name="distribution" value="ggx"/><rgb name="eta" value="1.65746, 0.880369, 0.521229"/><rgb name="k" value="9.22387, 6.26952, 4.837"/></bsdf>
	<bsdf type="roughplastic" id="roughplastic"><float name="alpha" value="0.2"/><string name="distribution" value="ggx"/><rgb name="diffuse_reflectance" value="0.1, 0.35, 0.7"/></bsdf>
	<bsdf type="roughdielectric" id="roughglass"><float name="alpha" value="0.1"/><string name="distribution" value="ggx"/><float name="int_ior" value="1.5"/><float name="ext_ior" value="1.0"/></bsdf>
	<bsdf type="plastic" id="plastic"><rgb name="diffuse_reflectance" value="0.7, 0.5, 0.1"/></bsdf>
	<bsdf type="conductor" id="metal"><rgb name="eta" value="0.2, 0.92, 1.1"/><rgb name="k" value="3.9, 2.45, 2.14"/></bsdf>
	<shape type="rectangle">
		<transform name="to_world"><matrix value="0 6 0 0 0 0 1 0 6 0 0 0 0 0 0 1"/></transform>
		<ref id="white"/>
	</shape>
	<shape type="rectangle">
		<transform name="to_world"><matrix value="6 0 0 0 0 0 -1 6 0 6 0 0 0 0 0 1"/></transform>
		<ref id="white"/>
	</shape>
	<shape type="rectangle">
		<transform name="to_world"><matrix value="6 0 0 0 0 3 0 3 0 0 1 -6 0 0 0 1"/></transform>
		<ref id="white"/>
	</shape>
	<shape type="rectangle">
		<transform name="to_world"><matrix value="0 6 0 0 3 0 0 3 0 0 -1 6 0 0 0 1"/></transform>
		<ref id="white"/>
	</shape>
	<shape type="rectangle">
		<transform name="to_world"><matrix value="0 0 1 -6 3 0 0 3 0 6 0 0 0 0 0 1"/></transform>
		<ref id="red"/>
	</shape>
	<shape type="rectangle">
		<transform name="to_world"><matrix value="0 0 -1 6 0 3 0 3 6 0 0 0 0 0 0 1"/></transform>
		<ref id="white"/>
	</shape>
	<shape type="rectangle">
		<transform name="to_world"><matrix value="1 0 0 0 0 0 -1 5.95 0 1 0 0 0 0 0 1"/></transform>
		<ref id="black"/>
		<emitter type="area"><rgb name="radiance" value="10, 10, 10"/></emitter>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="-3.60, -0.4, -4.60"/></transform>
		<ref id="roughmetal"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="-1.20, -0.4, -4.60"/></transform>
		<ref id="roughplastic"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="1.20, -0.4, -4.60"/></transform>
		<ref id="roughglass"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="3.60, -0.4, -4.60"/></transform>
		<ref id="white"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="-3.60, -0.4, -2.60"/></transform>
		<ref id="plastic"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="-1.20, -0.4, -2.60"/></transform>
		<ref id="metal"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="1.20, -0.4, -2.60"/></transform>
		<ref id="roughmetal"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="3.60, -0.4, -2.60"/></transform>
		<ref id="roughplastic"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="-3.60, -0.4, -0.60"/></transform>
		<ref id="roughglass"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="-1.20, -0.4, -0.60"/></transform>
		<ref id="white"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="1.20, -0.4, -0.60"/></transform>
		<ref id="plastic"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="3.60, -0.4, -0.60"/></transform>
		<ref id="metal"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="-3.60, -0.4, 1.40"/></transform>
		<ref id="roughmetal"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="-1.20, -0.4, 1.40"/></transform>
		<ref id="roughplastic"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="1.20, -0.4, 1.40"/></transform>
		<ref id="roughglass"/>
	</shape>
	<shape type="ply">
		<string name="filename" value="../../shared/data/meshes/stanford-bunny.ply"/>
		<transform name="to_world"><scale value="12"/><translate value="3.60, -0.4, 1.40"/></transform>
		<ref id="white"/>
	</shape>
</scene>
