"""A :class:`~robots.scene3d.scene.Scene` as MeshCat commands, and as an offline HTML page that plays it.

The viewer is MeshCat's (the ``main.min.js`` bundle that meshcat-python ships, three.js inside); the commands are
those of its programmatic API (``set_object``, ``set_transform``, ``set_property``, ``set_animation``, see the
viewer's Readme), written as JSON. A page needs no network and no server: the viewer, the meshes (base64 binary
STL) and the commands are inline ``<script>`` blocks, and a small script adds a play/pause button, a time
slider and a legend over the view. ``#t=SECONDS`` in the page's address (or in the address of the document that
embeds it) shows that instant, paused; ``#play`` starts playing at once.

meshcat-python's own ``Visualizer.static_html()`` asks a running MeshCat server for the scene and inlines the
viewer and every object's msgpack blob into one page; it is not used here because a report holds several
scenes: :func:`scene_embed` writes each scene as an ``<iframe srcdoc>`` whose page takes the viewer bundle and
the meshes from blocks of the enclosing document, so the 0.85 MB bundle and each mesh file appear once per
report, whatever the number of scenes and of robots in them.
"""

from __future__ import annotations

import base64
import html
import importlib.util
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robots.models import RobotError

from .scene import Scene

__all__ = ["ViewUnavailableError", "SceneEmbed", "scene_commands", "scene_embed", "scene_page", "viewer_js"]

INSTALL_HINT = 'pip install "tfs-imitation[view]"'
"""What installs the 3D view's optional dependency (meshcat-python, which ships the viewer)."""
CAMERA_OFFSET_M = (1.3, -1.35, 0.2)
"""Camera position relative to the point it looks at, in the scene's Z-up frame (front right, X anterior) [m]."""
JS_ID = "tfs3d-js"
"""Element id of the viewer bundle."""


class ViewUnavailableError(RuntimeError):
    """The 3D view cannot be drawn here (meshcat-python, which ships the viewer, is not installed)."""


def viewer_js() -> str:
    """MeshCat's viewer bundle (``meshcat/viewer/dist/main.min.js`` of meshcat-python).

    Returns
    -------
    str
        The JavaScript source.

    Raises
    ------
    ViewUnavailableError
        When meshcat-python is not installed (the message names the pip command).
    """
    spec = importlib.util.find_spec("meshcat")
    if spec is None or not spec.submodule_search_locations:
        raise ViewUnavailableError(f"the 3D view needs meshcat-python, which is not installed: {INSTALL_HINT}")
    path = Path(list(spec.submodule_search_locations)[0]) / "viewer" / "dist" / "main.min.js"
    if not path.is_file():
        raise ViewUnavailableError(f"meshcat-python is installed but its viewer {path} is missing; reinstall it: "
                                   f"{INSTALL_HINT}")
    return path.read_text(encoding="utf-8")


def _columns(m: np.ndarray) -> list:
    """A 4x4 matrix as three.js wants it: 16 numbers, column-major, rounded."""
    return [round(float(x), 6) for x in np.asarray(m, dtype=float).T.ravel()]


def _turn(a, b) -> np.ndarray:
    """The smallest rotation taking the direction ``a`` onto the direction ``b`` (3x3)."""
    a = np.asarray(a, dtype=float) / np.linalg.norm(a)
    b = np.asarray(b, dtype=float) / np.linalg.norm(b)
    axis, c = np.cross(a, b), float(np.dot(a, b))
    if np.linalg.norm(axis) < 1e-12:
        if c > 0:
            return np.eye(3)
        p = np.cross(a, np.eye(3)[int(np.argmin(np.abs(a)))])  # half a turn about an axis normal to a
        p /= np.linalg.norm(p)
        return 2.0 * np.outer(p, p) - np.eye(3)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


def _material(uuid: str, color: int, opacity: float, *, on_top: bool = False) -> dict:
    """A Phong material; a ghost's (opacity < 1) is drawn a little in front of a surface it coincides with (a
    uniform tint, not depth fighting); ``on_top``: drawn over everything (a force arrow inside a limb)."""
    ghost = opacity < 1.0
    out = {"uuid": uuid, "type": "MeshPhongMaterial", "color": int(color), "opacity": float(opacity),
           "transparent": ghost, "depthWrite": not (ghost or on_top), "side": 2, "shininess": 20}
    if ghost:
        out.update(polygonOffset=True, polygonOffsetFactor=-2.0, polygonOffsetUnits=-2.0)
    if on_top:
        out["depthTest"] = False
    return out


def _set_object(path: str, uid: str, geometry: dict, material: dict, matrix) -> dict:
    geometry = dict(geometry, uuid=f"g-{uid}")
    return {"type": "set_object", "path": path,
            "object": {"metadata": {"version": 4.5, "type": "Object"}, "geometries": [geometry],
                       "materials": [dict(material, uuid=f"m-{uid}")],
                       "object": {"uuid": f"o-{uid}", "type": "Mesh", "geometry": f"g-{uid}",
                                  "material": f"m-{uid}", "matrix": _columns(matrix),
                                  "renderOrder": 10 if material.get("depthTest") is False else 0}}}


def _geometry(v) -> dict:
    if v.kind == "mesh":
        return {"type": "_meshfile_geometry", "format": "stl", "data": {"$mesh": v.mesh}}
    if v.kind == "cylinder":
        return {"type": "CylinderGeometry", "radiusTop": v.size[0], "radiusBottom": v.size[0], "height": v.size[1],
                "radialSegments": 24}
    if v.kind == "box":
        return {"type": "BoxGeometry", "width": v.size[0], "height": v.size[1], "depth": v.size[2]}
    return {"type": "SphereGeometry", "radius": v.size[0], "widthSegments": 20, "heightSegments": 14}


def _pose_matrix(pose) -> np.ndarray:
    import pinocchio as pin

    x, y, z, qx, qy, qz, qw = (float(c) for c in pose)
    m = np.eye(4)
    m[:3, :3] = pin.Quaternion(qw, qx, qy, qz).normalized().toRotationMatrix()
    m[:3, 3] = (x, y, z)
    return m


def scene_commands(scene: Scene, *, play: bool = False) -> list[dict]:
    """The MeshCat commands that draw and animate ``scene``; a mesh's data is ``{"$mesh": key}`` (the key of
    :attr:`robots.scene3d.visuals.RobotVisuals.meshes`), to be filled in by the page or the live viewer.

    Parameters
    ----------
    scene : Scene
        The scene.
    play : bool
        Whether the animation starts when loaded.

    Returns
    -------
    list of dict
        ``set_property``, ``set_transform``, ``set_object`` commands, then one ``set_animation``.
    """
    cmds: list[dict] = [{"type": "set_property", "path": "/Axes/<object>", "property": "visible", "value": False},
                        {"type": "set_property", "path": "/Grid/<object>", "property": "visible", "value": False}]
    tracks = []
    centre = np.zeros(3)
    height = 1.0
    for a in scene.actors:
        robot = a.visuals.robot
        root = np.eye(4)
        root[:3, :3] = _turn(-np.asarray(robot.gravity, dtype=float), (0.0, 0.0, 1.0))  # up onto +Z
        root[:3, 3] = np.asarray(a.offset_m) + (0.0, 0.0, -a.visuals.floor_m)
        base = f"/meshcat/tfs/{a.key}"
        cmds.append({"type": "set_transform", "path": base, "matrix": _columns(root)})
        centre += root[:3, 3] / len(scene.actors)
        height = max(height, -a.visuals.floor_m)
        material = _material("", a.color, a.opacity)
        for j in a.drawn_joints():
            pose = a.poses[j]
            node = f"{base}/j{j}"
            if pose.shape[0] == 1:
                cmds.append({"type": "set_transform", "path": node, "matrix": _columns(_pose_matrix(pose[0]))})
            else:
                times = list(range(pose.shape[0]))
                tracks.append({"path": node, "clip": {"fps": scene.fps, "name": "default", "tracks": [
                    {"name": ".position", "type": "vector3", "times": times, "values": pose[:, :3].ravel().tolist()},
                    {"name": ".quaternion", "type": "quaternion", "times": times,
                     "values": pose[:, 3:].ravel().tolist()}]}})
            for n, v in enumerate(x for x in a.visuals.visuals if x.joint == j):
                cmds.append(_set_object(f"{node}/v{n}", f"{a.key}-{j}-{n}", _geometry(v), material, v.matrix))
    for i, arrow in enumerate(scene.arrows):
        node = f"/meshcat/tfs/{arrow.actor}/push{i}"
        head = min(0.08, 0.4 * arrow.length_m)
        turn = np.eye(4)
        turn[:3, :3] = _turn((0.0, 1.0, 0.0), arrow.direction)  # three.js's cylinder axis
        red = _material("", 0xE02020, 1.0, on_top=True)
        shaft_m, head_m = np.eye(4), np.eye(4)
        shaft_m[1, 3] = -head - 0.5 * (arrow.length_m - head)
        head_m[1, 3] = -0.5 * head
        cmds.append({"type": "set_transform", "path": node, "matrix": _columns(turn)})
        cmds.append(_set_object(f"{node}/shaft", f"push{i}-shaft", {"type": "CylinderGeometry", "radiusTop": 0.012,
                                "radiusBottom": 0.012, "height": arrow.length_m - head, "radialSegments": 16},
                                red, shaft_m))
        cmds.append(_set_object(f"{node}/head", f"push{i}-head", {"type": "CylinderGeometry", "radiusTop": 0.0,
                                "radiusBottom": 0.035, "height": head, "radialSegments": 16}, red, head_m))
        active = np.asarray(arrow.active, dtype=bool)
        changes = [0] + [f for f in range(1, active.size) if active[f] != active[f - 1]]
        tracks.append({"path": node, "clip": {"fps": scene.fps, "name": "default", "tracks": [
            {"name": ".position", "type": "vector3", "times": list(range(active.size)),
             "values": np.asarray(arrow.tip_m).ravel().tolist()},
            {"name": ".visible", "type": "bool", "times": changes, "values": [bool(active[f]) for f in changes]}]}})
    offsets = np.array([a.offset_m for a in scene.actors] or [(0.0, 0.0, 0.0)])[:, :2]
    spread = float(np.max(np.linalg.norm(offsets - offsets.mean(axis=0), axis=1)))
    target = np.array([centre[0], centre[1], 1.1 * height])
    floor = np.eye(4)
    floor[:3, :3] = _turn((0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    floor[:3, 3] = (centre[0], centre[1], -0.002)
    cmds.append(_set_object("/meshcat/tfs/floor", "floor", {"type": "CylinderGeometry", "radiusTop": 1.2 + spread,
                            "radiusBottom": 1.2 + spread, "height": 0.004, "radialSegments": 48},
                            _material("", 0xB8BCC2, 1.0), floor))
    cam = np.asarray(CAMERA_OFFSET_M) * (1.0 + spread)
    # three.js's orbit controls aim the camera at the world origin: the scene is moved so that the point looked at
    # is there; the camera's own frame is Y-up (three.js), where the scene's (x, y, z) offset is (x, z, -y)
    shift = np.eye(4)
    shift[:3, 3] = -target
    cmds.append({"type": "set_transform", "path": "/meshcat/tfs", "matrix": _columns(shift)})
    cmds.append({"type": "set_property", "path": "/Cameras/default/rotated/<object>", "property": "position",
                 "value": [round(float(cam[0]), 4), round(float(cam[2]), 4), round(float(-cam[1]), 4)]})
    cmds.append({"type": "set_animation", "path": "", "animations": tracks,
                 "options": {"play": bool(play), "repetitions": 1}})
    return cmds


def _meshes(scene: Scene) -> dict:
    out = {}
    for a in scene.actors:
        out.update(a.visuals.meshes)
    return out


def _script(element_id: str, kind: str, text: str) -> str:
    if "</script" in text.lower() or "<!--" in text:
        raise RobotError(f"block {element_id} cannot be inlined in a <script> element")
    return f'<script type="{kind}" id="{element_id}">{text}</script>'


def _json(obj) -> str:
    return json.dumps(obj, separators=(",", ":")).replace("</", "<\\/").replace("<!--", "<\\!--")


def _legend(scene: Scene) -> str:
    e = html.escape
    items = []
    for a in scene.actors:
        style = f"background:#{a.color:06x};opacity:{max(a.opacity, 0.35):g}"
        items.append(f"<span class=sw style='{style}'></span>{e(a.label)}")
    for arrow in scene.arrows:
        items.append(f"<span class=sw style='background:#e02020'></span>push: {e(arrow.label)}")
    return f"<b>{e(scene.title)}</b><br>" + "<br>".join(items)


_BOOT = r"""
(function(){
function asset(id){var e=document.getElementById(id);
 if(!e&&window.parent!==window){try{e=window.parent.document.getElementById(id);}catch(x){}}
 if(!e){throw new Error('3D view: block '+id+' is missing');} return e.textContent;}
var s=document.createElement('script'); s.textContent=asset('%(js)s'); document.head.appendChild(s);
var M={}; function mesh(k){ if(!M[k]){var b=atob(asset('tfs3d-mesh-'+k).trim()); var u=new Uint8Array(b.length);
 for(var i=0;i<b.length;i++){u[i]=b.charCodeAt(i);} M[k]=u;} return M[k]; }
var C=JSON.parse(asset('%(scene)s')); var D=%(duration)s;
var viewer=new MeshCat.Viewer(document.getElementById('pane'));
C.forEach(function(c){ if(c.type==='set_object'){c.object.geometries.forEach(function(g){
 if(g.data&&g.data.$mesh){g.data=mesh(g.data.$mesh);}});} viewer.handle_command(c); });
var A=viewer.animator; A.play(); A.pause();
var pp=document.getElementById('pp'), ts=document.getElementById('ts'), tl=document.getElementById('tl');
function seek(t){A.seek(t); A.display_progress(t); ts.value=t;}
pp.onclick=function(){ if(A.playing){A.pause();} else { if(A.time>=D-1e-3){seek(0);} A.play(); } };
ts.oninput=function(){ if(A.playing){A.pause();} seek(parseFloat(ts.value)); };
function tick(){ if(A.playing){ts.value=A.time;} tl.textContent=(+A.time).toFixed(2)+' / '+D.toFixed(2)+' s';
 pp.textContent=A.playing?'Pause':'Play'; requestAnimationFrame(tick); }
var h=location.hash||''; if(!h&&window.parent!==window){try{h=window.parent.location.hash||'';}catch(x){}}
var m=h.match(/t=([0-9.]+)/); seek(m?parseFloat(m[1]):0);
if(h.indexOf('play')>=0){A.play();}
tick(); document.body.setAttribute('data-ready','1');
})();
"""

_STYLE = ("body{margin:0;overflow:hidden;font:13px sans-serif}#pane{width:100vw;height:100vh;overflow:hidden}"
          "#bar{position:absolute;left:0;right:0;bottom:0;display:flex;gap:8px;align-items:center;padding:5px 8px;"
          "background:rgba(255,255,255,.85)}#ts{flex:1}#legend{position:absolute;left:8px;top:6px;padding:4px 8px;"
          "background:rgba(255,255,255,.8);border-radius:4px;max-width:60%}"
          ".sw{display:inline-block;width:11px;height:11px;margin-right:5px;border:1px solid #555;"
          "vertical-align:-1px}")


def _document(scene: Scene, scene_id: str, blocks: str) -> str:
    boot = _BOOT % {"js": JS_ID, "scene": scene_id, "duration": repr(round(scene.duration_s, 4))}
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>" + html.escape(scene.title) +
            f"</title><style>{_STYLE}</style></head><body><div id='pane'></div>"
            f"<div id='legend'>{_legend(scene)}</div><div id='bar'><button id='pp'>Play</button>"
            f"<input id='ts' type='range' min='0' max='{scene.duration_s:.4f}' step='{1 / scene.fps:.4f}' value='0'>"
            f"<span id='tl'></span></div>{blocks}<script>{boot}</script></body></html>")


def _asset_blocks(scene: Scene) -> dict:
    blocks = {JS_ID: _script(JS_ID, "text/plain", viewer_js())}
    for key, data in _meshes(scene).items():
        blocks[f"tfs3d-mesh-{key}"] = _script(f"tfs3d-mesh-{key}", "text/plain",
                                              base64.b64encode(data).decode("ascii"))
    return blocks


def scene_page(scene: Scene) -> str:
    """A self-contained HTML page that plays ``scene`` offline (viewer, meshes and commands inline).

    Parameters
    ----------
    scene : Scene
        The scene.

    Returns
    -------
    str
        The page.

    Raises
    ------
    ViewUnavailableError
        When meshcat-python is not installed.
    """
    blocks = "".join(_asset_blocks(scene).values())
    blocks += _script("tfs3d-scene", "application/json", _json(scene_commands(scene)))
    return _document(scene, "tfs3d-scene", blocks)


@dataclass(frozen=True)
class SceneEmbed:
    """A scene for a larger HTML document.

    Attributes
    ----------
    assets : dict of str to str
        Element id -> ``<script>`` block (the viewer bundle, each mesh, the scene's commands); a document holds
        each id once, before the first ``html`` that needs it.
    html : str
        The ``<iframe srcdoc>`` that plays the scene.
    """

    assets: dict
    html: str


def scene_embed(scene: Scene, scene_id: str, *, height_px: int = 460) -> SceneEmbed:
    """``scene`` as an ``<iframe>`` of a larger self-contained document, its blocks shared with other scenes.

    Parameters
    ----------
    scene : Scene
        The scene.
    scene_id : str
        Element id of the scene's commands, unique in the document.
    height_px : int
        Height of the frame [CSS px].

    Returns
    -------
    SceneEmbed
        The shared blocks and the frame.

    Raises
    ------
    ViewUnavailableError
        When meshcat-python is not installed.
    """
    assets = _asset_blocks(scene)
    assets[scene_id] = _script(scene_id, "application/json", _json(scene_commands(scene)))
    doc = _document(scene, scene_id, "")
    frame = (f"<iframe class='tfs3d' title='{html.escape(scene.title)}' style='width:100%;height:{height_px}px;"
             f"border:1px solid #ddd' srcdoc=\"{html.escape(doc, quote=True)}\"></iframe>")
    return SceneEmbed(assets=assets, html=frame)
