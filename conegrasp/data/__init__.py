"""Data: the paper's grasps (examples), its printed numbers and errata (paper, read only by
the report), and test meshes (test_objects)."""
