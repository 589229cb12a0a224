"""A meshcat scene kept in memory and written as one standalone HTML file.

Stands in for meshcat's client window (``meshcat.Visualizer(window=...)``),
so the same scene code draws to a live server or to a file. The file holds
meshcat's viewer script and every command, replayed in order when the page
loads: it opens from disk with no server and no network. (meshcat's own
``static_html`` needs a running server and replays the commands
asynchronously, in no guaranteed order.)
"""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any

import meshcat
import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk

VIEWER_SCRIPT = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"

PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{script}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = [
{commands}
  ];
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var j = 0; j < text.length; j++) bytes[j] = text.charCodeAt(j);
    viewer.handle_command_bytearray(bytes);
  }}
}})();
</script>
</body>
</html>
"""


class OfflineWindow:
    """Collects meshcat commands into a scene tree, as the meshcat server does."""

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.web_url = ""

    def send(self, command: Any) -> None:  # a meshcat.commands object
        """Apply one command (what meshcat's client sends to a server)."""
        data = command.lower()
        kind = data["type"]
        path = [x for x in data["path"].split("/") if x]
        packed = umsgpack.packb(data)
        if kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed

    def commands(self) -> list[bytes]:
        """Every command of the scene, parents before children, animations last."""
        ordered, animations = [], []
        for node in walk(self.tree):
            ordered += [x for x in (node.object, *node.properties, node.transform) if x is not None]
            if node.animation is not None:
                animations.append(node.animation)
        return ordered + animations

    def get_scene(self, title: str = "meshcat") -> str:
        """The scene as one HTML page that needs no server and no network."""
        commands = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in self.commands())
        script = VIEWER_SCRIPT.read_text(encoding="utf-8")
        return PAGE.format(title=html.escape(title), script=script, commands=commands)
