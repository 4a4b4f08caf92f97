//! File formats: NumPy .npy/.npz (in progress)
