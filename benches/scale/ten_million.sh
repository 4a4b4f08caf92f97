#!/bin/sh
# Write a 10,000,040-triangle scene (issue 19, "Scale"): ten builtin:knot meshes (1,000,000
# triangles each) in a closed room with a ceiling lamp, to the path given (default
# /tmp/luch-10m.toml). Nothing is read from disk: the knots are procedural.
#   sh benches/scale/ten_million.sh /tmp/luch-10m.toml
#   /usr/bin/time -v target/release/luch render /tmp/luch-10m.toml --spp 4 --out /tmp/10m.exr
set -eu
out=${1:-/tmp/luch-10m.toml}
{
  cat <<'HEAD'
# 10 builtin:knot (1M triangles each) in a room: 10,000,040 triangles (benches/scale/ten_million.sh)
[film]
width = 640
height = 480
spp = 4
[integrator]
type = "path"
[camera]
eye = [0, 2.6, 5.6]
look_at = [0, 1.2, -1.5]
up = [0, 1, 0]
fov = 65
[materials.white]
type = "diffuse"
reflectance = 0.7
[materials.light]
type = "diffuse"
reflectance = 0
emission = 10
HEAD
  for w in "floor:-6 0 -6:0 0 12:12 0 0" "ceiling:-6 6 -6:12 0 0:0 0 12" "back:-6 0 -6:12 0 0:0 6 0" \
           "front:-6 0 6:0 6 0:12 0 0" "left:-6 0 -6:0 6 0:0 0 12" "right:6 0 -6:0 0 12:0 6 0" \
           "lamp:-1 5.95 -1:2 0 0:0 0 2"; do
    n=${w%%:*}; r=${w#*:}; c=${r%%:*}; r=${r#*:}; e1=${r%%:*}; e2=${r#*:}
    m=white; [ "$n" = lamp ] && m=light
    printf '[[shapes]]\nname = "%s"\ntype = "quad"\ncorner = [%s]\nedge1 = [%s]\nedge2 = [%s]\nmaterial = "%s"\n' \
      "$n" "$(echo $c | tr ' ' ',')" "$(echo $e1 | tr ' ' ',')" "$(echo $e2 | tr ' ' ',')" "$m"
  done
  k=0
  for z in -3.5 0.5; do for x in -4 -2 0 2 4; do
    printf '[[shapes]]\nname = "knot%d"\ntype = "mesh"\nfile = "builtin:knot"\nmaterial = "white"\ntransform = [{ scale = 0.8 }, { translate = [%s, 1.5, %s] }]\n' $k $x $z
    k=$((k + 1))
  done; done
} > "$out"
echo "wrote $out"
