"""Rendering: off-screen (H, W, 3) uint8 frames through matplotlib's Agg canvas, GIFs, the viewer.

The renderer reads a state and never changes it. The interactive viewer (`msenv-view`) and the
`HumanWindow` used by render_mode="human" live in `msenv.render.viewer` and import pyplot there;
the viewer's colliding scene, grown one dropped body at a time, is `Scene`.
"""

from msenv.render.gif import write_gif
from msenv.render.renderer import SPRING_COLORINGS, STYLES, Renderer, tile_frames
from msenv.render.scene import Scene

__all__ = ["Renderer", "STYLES", "SPRING_COLORINGS", "Scene", "tile_frames", "write_gif"]
