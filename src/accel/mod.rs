//! Acceleration structure: obvhs build, flattened wide BVH, traversal (in progress)
