"""A :class:`~robots.scene3d.scene.Scene` in a live MeshCat viewer: meshcat-python's server on this machine
(``meshcat.Visualizer()``, a browser page at the address it prints), the same commands as the offline page,
meshes sent as binary STL; MeshCat's control panel (Open Controls > Animations) plays, pauses and scrubs.
"""

from __future__ import annotations

import copy

from .page import INSTALL_HINT, ViewUnavailableError, scene_commands
from .scene import Scene

__all__ = ["LiveCommand", "live_commands", "show_live"]


class LiveCommand:
    """One command for meshcat-python's ``ViewerWindow.send`` (which calls :meth:`lower`).

    Parameters
    ----------
    data : dict
        The command, with its ``type`` and ``path``.
    """

    __slots__ = ("data",)

    def __init__(self, data: dict) -> None:
        self.data = data

    def lower(self) -> dict:
        """The command as meshcat-python sends it (msgpack of this dict).

        Returns
        -------
        dict
            The command.
        """
        return self.data


def live_commands(scene: Scene) -> list[LiveCommand]:
    """The commands of ``scene`` with each mesh's bytes in place of its key, playing when loaded.

    Parameters
    ----------
    scene : Scene
        The scene.

    Returns
    -------
    list of LiveCommand
        Ready for ``Visualizer.window.send``.
    """
    meshes = {}
    for a in scene.actors:
        meshes.update(a.visuals.meshes)
    out = []
    for cmd in scene_commands(scene, play=True):
        if cmd["type"] == "set_object":
            cmd = copy.deepcopy(cmd)
            for g in cmd["object"]["geometries"]:
                if isinstance(g.get("data"), dict) and "$mesh" in g["data"]:
                    g["data"] = meshes[g["data"]["$mesh"]]
        out.append(LiveCommand(cmd))
    return out


def show_live(scene: Scene, *, open_browser: bool = False, visualizer=None):
    """Start a MeshCat server (unless ``visualizer`` is given) and draw ``scene`` in it.

    Parameters
    ----------
    scene : Scene
        The scene.
    open_browser : bool
        Open the viewer's address in the default browser.
    visualizer : meshcat.Visualizer, optional
        An existing viewer (default: a new one, with its own server process).

    Returns
    -------
    meshcat.Visualizer
        The viewer (its ``url()`` is the page to open; the server stops with this process).

    Raises
    ------
    ViewUnavailableError
        When meshcat-python is not installed.
    """
    if visualizer is None:
        try:
            import meshcat
        except ImportError as exc:
            raise ViewUnavailableError(f"the live 3D view needs meshcat-python ({exc}): {INSTALL_HINT}") from None
        visualizer = meshcat.Visualizer()
    visualizer.delete()
    for cmd in live_commands(scene):
        visualizer.window.send(cmd)
    if open_browser:
        visualizer.open()
    return visualizer
