//! Scene input: meshes (in progress)
