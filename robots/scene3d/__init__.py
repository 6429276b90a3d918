"""The robot in 3D: runs as MeshCat animations, in an offline HTML page or a live MeshCat viewer.

Modules
-------
visuals
    The URDF's visual geometry through Pinocchio's visual model (meshes held once, primitives).
scene
    A run (joint trajectories at the control rate) as frames at :data:`~robots.scene3d.scene.FRAME_RATE_HZ`,
    robots as actors (a ghost is a translucent one), pushes as arrows.
page
    The scene as MeshCat commands and as an offline HTML page or an ``<iframe>`` of a larger document; needs
    meshcat-python (``pip install "tfs-imitation[view]"``), which ships the viewer.
live
    The scene in a live MeshCat viewer (meshcat-python's server on this machine).
"""

from .live import live_commands, show_live
from .page import SceneEmbed, ViewUnavailableError, scene_commands, scene_embed, scene_page
from .scene import FRAME_RATE_HZ, Actor, Arrow, Scene, actor, frame_indices, push_arrow
from .visuals import NoVisualsError, RobotVisuals, Visual, robot_visuals

__all__ = ["FRAME_RATE_HZ", "Actor", "Arrow", "NoVisualsError", "RobotVisuals", "Scene", "SceneEmbed",
           "ViewUnavailableError", "Visual", "actor", "frame_indices", "push_arrow", "robot_visuals",
           "live_commands", "scene_commands", "scene_embed", "scene_page", "show_live"]
