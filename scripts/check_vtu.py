#!/usr/bin/env python3
"""Independent check of a `vpg stress` output folder with meshio (pip install meshio).

Reads DIR/stress.vtu with meshio (not our code) and DIR/summary.json, and checks that the
cells are what ParaView needs (hexahedra, lines and surface triangles, every hexahedron
the right way out: positive volume; the triangles a closed surface facing outwards:
positive enclosed volume), that the point data is there with one value per point, and that the
numbers agree with the summary (node and cell counts, surface nodes, maximum damage and
von Mises, hot spots on the surface at their coordinates). Exit 0 when all hold, 1 with
the failed checks listed, 3 when meshio is not installed (the caller skips).

    python3 scripts/check_vtu.py stress-out/
"""

import json
import sys

try:
    import meshio
    import numpy as np
except ImportError as e:  # the Rust test prints SKIPPED on 3
    print(f"check_vtu: {e}; pip install meshio", file=sys.stderr)
    sys.exit(3)


def hex_volumes(points, cells):
    """Volume of each 8-node hexahedron by 5-tetrahedron split (VTK node order)."""
    p = points[cells]  # (n, 8, 3)
    tets = [(0, 1, 3, 4), (1, 2, 3, 6), (1, 4, 5, 6), (3, 4, 6, 7), (1, 3, 4, 6)]
    vol = np.zeros(len(cells))
    for a, b, c, d in tets:
        vol += np.einsum(
            "ij,ij->i", np.cross(p[:, b] - p[:, a], p[:, c] - p[:, a]), p[:, d] - p[:, a]
        ) / 6.0
    return vol


def main(folder):
    fails = []
    mesh = meshio.read(f"{folder}/stress.vtu")
    summary = json.load(open(f"{folder}/summary.json"))
    n = len(mesh.points)
    if n != summary["nodes"]:
        fails.append(f"{n} points, summary says {summary['nodes']} nodes")
    blocks = {b.type: b.data for b in mesh.cells}
    n_hex = len(blocks.get("hexahedron", []))
    n_line = len(blocks.get("line", []))
    n_tri = len(blocks.get("triangle", []))
    want = summary.get("cells", {})
    if n_hex != want.get("hex8", 0) or n_line != want.get("beam2", 0) or n_tri != want.get("tri3", 0):
        fails.append(f"cells: {n_hex} hexahedra, {n_line} lines, {n_tri} triangles; summary {want}")
    if n_tri:
        p = np.asarray(mesh.points)[np.asarray(blocks["triangle"])]  # (n, 3, 3)
        # Divergence theorem: a closed outward surface encloses sum a.(b x c)/6 > 0.
        vol = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0
        if vol <= 0:
            fails.append(f"surface triangles enclose {vol} m^3 (inside out or not closed)")
        print(f"triangles: {n_tri}, enclosed volume {vol:.6e} m^3")
    if n_hex:
        vol = hex_volumes(np.asarray(mesh.points), np.asarray(blocks["hexahedron"]))
        if (vol <= 0).any():
            fails.append(f"{int((vol <= 0).sum())} hexahedra inside out (volume <= 0)")
        print(f"hexahedra: {n_hex}, total volume {vol.sum():.6e} m^3")
    for name in ["max_von_mises_pa", "damage", "critical_plane_normal", "surface"]:
        if name not in mesh.point_data:
            fails.append(f"point data {name} missing")
    if fails:
        print("\n".join(fails))
        return 1
    pd = mesh.point_data
    surface = np.asarray(pd["surface"]).reshape(-1) > 0.5
    if surface.sum() != summary["surface_nodes"]:
        fails.append(f"{surface.sum()} surface flags, summary {summary['surface_nodes']}")
    damage = np.asarray(pd["damage"]).reshape(-1)
    if (damage[~surface] != 0).any():
        fails.append("damage evaluated at interior nodes")
    if not np.isclose(damage.max(), summary["max_damage"], rtol=1e-9, atol=0):
        fails.append(f"max damage {damage.max()} vs summary {summary['max_damage']}")
    vm = np.asarray(pd["max_von_mises_pa"]).reshape(-1)
    if not np.isclose(vm.max(), summary["max_von_mises_pa"], rtol=1e-9):
        fails.append(f"max von Mises {vm.max()} vs summary {summary['max_von_mises_pa']}")
    normals = np.asarray(pd["critical_plane_normal"]).reshape(n, 3)
    lengths = np.linalg.norm(normals[surface], axis=1)
    if not np.allclose(lengths[damage[surface] > 0], 1.0, atol=1e-9):
        fails.append("critical-plane normals of damaged nodes are not unit vectors")
    for h in summary["hot_spots"]:
        k = h["node"]
        if not surface[k]:
            fails.append(f"hot spot node {k} is not on the surface")
        if not np.allclose(mesh.points[k], [h["x_m"], h["y_m"], h["z_m"]], atol=1e-12):
            fails.append(f"hot spot node {k}: coordinates differ")
        if not np.isclose(damage[k], h["damage"], rtol=1e-9, atol=0):
            fails.append(f"hot spot node {k}: damage differs")
    print(f"points: {n}, surface: {int(surface.sum())}, lines: {n_line}, max damage {damage.max():.3e}")
    if fails:
        print("\n".join(fails))
        return 1
    print("check_vtu: OK")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
