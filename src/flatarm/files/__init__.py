"""The files layer: model files (MJCF, URDF, SDF) and trajectory files that carry flatarm's arms and plans out.

Writers here are atomic (:func:`flatarm.base.io.atomic_path`); readers refuse what flatarm cannot honour with one
line naming the file, the element and the value.
"""
