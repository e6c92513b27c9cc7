"""graspd's 3D viewer in the browser: scenes (scene.py), the page (page.py, static/), its web
server (server.py) and recorded clutter runs (runs.py)."""
