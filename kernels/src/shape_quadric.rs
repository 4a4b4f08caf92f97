//! Ray / canonical quadric shapes (sphere, truncated cone with caps). Being written.
