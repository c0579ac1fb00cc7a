"""Imaging for the transferability filter's structural check (thesis S9.1,
Fig. S8): autocrop, k-means tissue classification, a deterministic voxel
renderer, Hausdorff distances and the structural-error grid search."""
