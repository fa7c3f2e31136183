"""Figures (matplotlib, Agg backend), meshes (trimesh) and Foxglove scene output.

One module per pipeline stage (``viz/segment.py``, ``viz/fit.py``, …); nothing here is imported
by the numerical core, so plotting stays optional at run time.
"""
