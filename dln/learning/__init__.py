"""deep_local_nav's Python side of the learned models.

Kept light on purpose: importing ``models`` imports nothing heavy (no torch, no ROS).
Submodules:

- ``models.features``: THE one place that turns raw inputs (scan, odometry, tf, tracked
  people, global plan) into network inputs and labels. Imported by the dataset builder
  and by the navigation node, so training and deployment cannot drift apart.
- ``models.dataset``: bags -> one HDF5 dataset (``scripts/build_dataset``).
"""
