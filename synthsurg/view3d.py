"""3D inspection of a world with pyvista, offscreen: tissue (textured), tools, keypoints, the camera
path and a few camera frusta. For looking at a scene, not for the ground truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from synthsurg.errors import InputError
from synthsurg.world.timeline import World


def _frustum(pose: np.ndarray, k: np.ndarray, w: int, h: int, depth_mm: float):
    import pyvista as pv

    corners = np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], float)
    rays = np.column_stack([(corners - k[:2, 2]) / k[0, 0], np.ones(4)]) * depth_mm
    pts = np.vstack([pose[:3, 3], rays @ pose[:3, :3].T + pose[:3, 3]])
    faces = np.hstack([[3, 0, 1, 2], [3, 0, 2, 3], [3, 0, 3, 4], [3, 0, 4, 1], [4, 1, 2, 3, 4]])
    return pv.PolyData(pts, faces)


def render_world(world: World, out_png: Path, keypoints=(), window_px: tuple[int, int] = (1200, 900)) -> Path:
    """keypoints: MaterialPoints to mark (green) on the tissue."""
    try:
        import pyvista as pv
    except ImportError as e:
        raise InputError("the 3D view needs pyvista: pip install -e '.[viz]'") from e
    n = world.n_frames
    busiest = max(range(n), key=lambda f: sum(p.active(world.time_s(f)) for p in world.passes)) if world.passes else 0
    state = world.state(busiest)
    p = pv.Plotter(off_screen=True, window_size=window_px)
    for part, maps in zip(world.tissue.parts, world.maps):  # each organ with its own texture
        f = world.tissue.faces[part.faces] - part.first_vertex
        tissue = pv.PolyData(state.tissue_mm[part.vertices], np.column_stack([np.full(len(f), 3), f]).ravel())
        tissue.active_texture_coordinates = world.tissue.uv[part.vertices].astype(np.float32)
        p.add_mesh(tissue, texture=pv.Texture(np.ascontiguousarray(maps.albedo[::-1])), smooth_shading=True)
    for mesh, verts, tp in zip(world.tool_meshes, state.tools_mm, world.passes):
        if tp.active(state.t_s):
            tf = np.column_stack([np.full(len(mesh.faces), 3), mesh.faces]).ravel()
            p.add_mesh(pv.PolyData(verts, tf), color="silver", metallic=0.8, pbr=True, roughness=0.3)
    centres = world.poses[:, :3, 3]
    p.add_mesh(pv.lines_from_points(centres), color="yellow", line_width=3)
    for f in np.linspace(0, n - 1, 5).round().astype(int):
        p.add_mesh(_frustum(world.poses[f], world.rig.k_left, world.rig.width_px, world.rig.height_px, 12.0),
                   color="cyan", style="wireframe", line_width=2)
    if keypoints:
        from synthsurg.truth.keypoints import positions

        p.add_mesh(pv.PolyData(positions(list(keypoints), world.tissue.faces, state.tissue_mm)), color="lime",
                   point_size=14, render_points_as_spheres=True)
    p.add_text(f"{world.spec.name}: frame {busiest}, camera path (yellow), frusta (cyan)", font_size=10)
    look = world.target_mm
    eye = look + np.array([-1.0, -1.3, 0.9]) * world.spec.camera.distance_mm[1]
    p.camera_position = [tuple(eye), tuple(look), (0, 0, 1)]
    p.reset_camera()  # keep the direction, fit tissue, path and frusta
    p.camera.zoom(1.8)
    p.screenshot(str(out_png))
    p.close()
    return out_png
