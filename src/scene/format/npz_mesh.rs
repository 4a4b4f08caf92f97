//! Triangle meshes stored as `.npz` archives: `vertices` (float32, shape (V, 3)) and
//! `triangles` (uint32 or int32/int64, shape (T, 3)), the layout `luch bench --dump-rays` writes
//! as `mesh.npz` and `benches/peers/embree.py` reads. Loading it back lets `luch trace` replay
//! a batch on exactly the triangles, in exactly the order, a peer traced — so primitive ids
//! agree even when the batch came from a scene file whose flattening order (or analytic
//! shapes) `load_triangles` would not reproduce.

use crate::io::npy::NpyArray;
use crate::scene::mesh::{At, Fault, Mesh, MeshError};

fn syntax(file: &str, msg: String) -> MeshError {
    MeshError::at(file, At::Whole, Fault::Syntax(msg))
}

/// The (N, 3) array `name` of the archive, with a message naming the member on any mismatch.
fn member<'a>(
    file: &str,
    members: &'a [(String, NpyArray)],
    name: &str,
) -> Result<&'a NpyArray, MeshError> {
    let a = members
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, a)| a)
        .ok_or_else(|| {
            let have: Vec<&str> = members.iter().map(|(n, _)| n.as_str()).collect();
            syntax(
                file,
                format!(
                    "no '{name}' array (a mesh .npz holds 'vertices' and 'triangles'; this one \
                     has: {})",
                    if have.is_empty() {
                        "nothing".to_string()
                    } else {
                        have.join(", ")
                    }
                ),
            )
        })?;
    if a.shape.len() != 2 || a.shape[1] != 3 {
        return Err(syntax(
            file,
            format!(
                "'{name}' has shape {}, expected (N, 3)",
                crate::io::npy::shape_str(&a.shape)
            ),
        ));
    }
    if a.fortran_order {
        return Err(syntax(
            file,
            format!("'{name}' is stored in Fortran order; write it C-contiguous"),
        ));
    }
    Ok(a)
}

/// Parse a mesh `.npz` (the bytes of the whole archive).
pub fn parse(file: &str, bytes: &[u8]) -> Result<Mesh, MeshError> {
    let members = crate::io::npz::read_npz_bytes(bytes)
        .map_err(|e| syntax(file, format!("not a readable .npz archive: {e}")))?;
    let v = member(file, &members, "vertices")?;
    let t = member(file, &members, "triangles")?;
    let verts: Vec<f32> = v.to_vec::<f32>().ok_or_else(|| {
        syntax(
            file,
            format!("'vertices' has dtype {}, expected float32 (<f4)", v.descr),
        )
    })?;
    // Indices: unsigned 32-bit as luch writes them, or the signed types numpy makes by default;
    // a negative or too large index is named with its triangle.
    let idx: Vec<i64> = if let Some(x) = t.to_vec::<u32>() {
        x.into_iter().map(i64::from).collect()
    } else if let Some(x) = t.to_vec::<i32>() {
        x.into_iter().map(i64::from).collect()
    } else if let Some(x) = t.to_vec::<i64>() {
        x
    } else {
        return Err(syntax(
            file,
            format!(
                "'triangles' has dtype {}, expected uint32, int32 or int64",
                t.descr
            ),
        ));
    };
    let nv = v.shape[0];
    let mut triangles = Vec::with_capacity(t.shape[0]);
    for (face, c) in idx.chunks_exact(3).enumerate() {
        let mut tri = [0u32; 3];
        for (k, &i) in c.iter().enumerate() {
            if i < 0 || i as u64 >= nv as u64 {
                return Err(MeshError::at(
                    file,
                    At::Whole,
                    Fault::IndexOutOfRange {
                        face,
                        index: i,
                        vertices: nv,
                    },
                ));
            }
            tri[k] = i as u32;
        }
        triangles.push(tri);
    }
    if triangles.is_empty() {
        return Err(MeshError::at(file, At::Whole, Fault::NoTriangles));
    }
    let positions: Vec<[f32; 3]> = verts.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    let mesh = Mesh::new(
        crate::scene::mesh::file_name(file),
        positions,
        None,
        triangles,
    );
    mesh.validate()?;
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::npz::NpzWriter;

    fn archive(verts: &[f32], vshape: &[usize], tris: &[u32], tshape: &[usize]) -> Vec<u8> {
        let mut w = NpzWriter::new();
        w.add_f32("vertices", vshape, verts).unwrap();
        w.add_u32("triangles", tshape, tris).unwrap();
        let mut out = Vec::new();
        w.write_to(&mut out).unwrap();
        out
    }

    #[test]
    fn round_trip_keeps_order_and_values() {
        let verts = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.5];
        let tris = [0, 1, 2, 1, 3, 2];
        let m = parse("m.npz", &archive(&verts, &[4, 3], &tris, &[2, 3])).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [1, 3, 2]]);
        assert_eq!(m.positions[3], [1.0, 1.0, 0.5]);
    }

    #[test]
    fn bad_archives_are_named() {
        let verts = [0.0f32; 9];
        let e = parse("m.npz", &archive(&verts, &[3, 3], &[0, 1, 3], &[1, 3]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("m.npz") && e.contains('3'), "{e}");
        let e = parse("m.npz", &archive(&verts, &[9], &[0, 1, 2], &[1, 3]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("'vertices' has shape"), "{e}");
        let e = parse("m.npz", b"not a zip").unwrap_err().to_string();
        assert!(e.contains("m.npz") && e.contains(".npz"), "{e}");
        let mut w = NpzWriter::new();
        w.add_f32("positions", &[3, 3], &verts).unwrap();
        let mut out = Vec::new();
        w.write_to(&mut out).unwrap();
        let e = parse("m.npz", &out).unwrap_err().to_string();
        assert!(
            e.contains("no 'vertices'") && e.contains("positions"),
            "{e}"
        );
        let e = parse(
            "m.npz",
            &archive(&[f32::NAN; 9], &[3, 3], &[0, 1, 2], &[1, 3]),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("m.npz"), "{e}");
    }
}
