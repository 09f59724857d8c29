"""Headless matplotlib scenes of piles and their measurements (Agg; never Taichi).

>>> from taichipile.render import render_scene, SCENES
>>> render_scene("chains", [pile], "chains.png", size=(8, 4), dpi=150)   # doctest: +SKIP

The scenes draw on ``matplotlib.figure.Figure`` objects, never on pyplot's global
state, and importing this package never selects a backend: they are headless anywhere,
and a notebook keeps its inline plots. Importing ``taichipile`` alone never imports
matplotlib.
"""

from .scenes import FORMATS, SCENES, Scene, draw_scene, render_scene, scene_names

__all__ = ["SCENES", "FORMATS", "Scene", "render_scene", "draw_scene", "scene_names"]
