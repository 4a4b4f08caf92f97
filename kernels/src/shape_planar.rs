//! Ray / canonical planar shapes (plane, disk, box, polygon). Being written.
