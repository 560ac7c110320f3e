"""A run in the formats of other tools: ``morphogen export RUN_DIR --FORMAT FILE``.

- ``vtk.py``: VTK unstructured grids (``.vtu``, a ``.pvd`` series) for ParaView
  and other VTK readers, written through meshio.

Importing this package imports neither meshio nor rerun.
"""
