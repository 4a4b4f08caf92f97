//! File formats: NumPy `.npy` arrays and `.npz` archives (rays in, hits out, meshes for peers).

pub mod input;
pub mod npy;
pub mod npz;
pub mod output;
pub mod pfm;

pub use npy::{
    read_f32_matrix, read_npy, write_npy, write_npy_f32, write_npy_file, write_npy_u32,
    write_npy_u8, Dtype, Kind, NpyArray, NpyElement, NpyError, NpyErrorKind,
};
pub use npz::{read_npz, read_npz_bytes, NpzWriter};
