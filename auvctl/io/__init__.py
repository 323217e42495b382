"""Files a run leaves: atomic writes, the HDF5 log, JSON lines, study folders, file names."""
