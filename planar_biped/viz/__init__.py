"""Pictures of gaits: the meshcat replay (live, inline, offline HTML), its frames, and the figures.

:func:`replay` and :class:`Replay` (from :mod:`planar_biped.viz.meshcat_viewer`) are the entry
points a notebook uses; the figures of the study are in :mod:`planar_biped.viz.plots`. Importing
this package does not import meshcat or matplotlib.
"""

from planar_biped.viz.meshcat_viewer import GRF_SCALE, Replay, record, replay, visual_geometry

__all__ = ["GRF_SCALE", "Replay", "record", "replay", "visual_geometry"]
