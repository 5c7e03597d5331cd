"""Result files and operational products: HDF5 result files, checkpoints, CCSDS messages, CSV tables."""
