"""Headless matplotlib scenes of piles and their measurements (Agg; never Taichi).

>>> from taichipile.render import render_scene, SCENES
>>> render_scene("chains", [pile], "chains.png", size=(8, 4), dpi=150)   # doctest: +SKIP

Importing this package selects the Agg backend unless pyplot is already in use (a
notebook keeps its own backend); the scenes draw on ``matplotlib.figure.Figure``
objects, never on pyplot's global state, so they are headless either way. Importing
``taichipile`` alone never imports matplotlib.
"""

import sys

import matplotlib

if "matplotlib.pyplot" not in sys.modules:
    matplotlib.use("Agg")

from .scenes import FORMATS, SCENES, Scene, draw_scene, render_scene, scene_names  # noqa: E402

__all__ = ["SCENES", "FORMATS", "Scene", "render_scene", "draw_scene", "scene_names"]
