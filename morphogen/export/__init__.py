"""A run in the formats of other tools: ``morphogen export RUN_DIR --FORMAT FILE``.

- ``vtk.py``: VTK unstructured grids (``.vtu``, a ``.pvd`` series) for ParaView
  and other VTK readers, written through meshio.
- ``body.py``: the body of the physical phase as MJCF (MuJoCo) or URDF (its
  skeleton: PyBullet, ROS, Gazebo, Isaac).

Importing this package imports neither meshio nor rerun.
"""
